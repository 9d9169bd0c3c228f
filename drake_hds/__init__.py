"""drake_hds: robot skills from movement primitives coordinated by hierarchical dynamical systems.

An implementation on Drake of "Adaptive Movement Sequences and Predictive Decisions based on
Hierarchical Dynamical Systems". The library is organised in floors; a floor imports only the
floors below it:

- ``drake_hds.neural``: neuron math (paper Eq. 3-4), the ActivationDynamics system (Eq. 5-12)
  and fixed-point / bifurcation analysis.
- ``drake_hds.primitives``: movement primitives and the task coordinates they live on.
- ``drake_hds.robot``: the Barrett WAM + BarrettHand plant and scenes from ``models/``.
- ``drake_hds.control``: task-space inverse dynamics (Eq. 2).
- ``drake_hds.outputs``: figures, Meshcat replay, diagram rendering.
- ``drake_hds.cli``: the ``drake-hds`` command.
"""

__version__ = "0.1.0"
