"""Figures, Meshcat replay and diagram rendering."""
