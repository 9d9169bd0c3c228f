"""A copy of the shipped Grasp Box spec with one text edit, for tests that change a weight."""

from pathlib import Path

from drake_hds.scenario import DIAGRAMS_DIR


def edited_grasp_box(tmp_path: Path, old: str, new: str, *, count: int = 1,
                     name: str = "grasp_box_edited.yaml") -> Path:
    """Writes diagrams/grasp_box.yaml with every ``old`` replaced by ``new`` (checking that
    it occurs ``count`` times) into ``tmp_path``; returns the file."""
    text = (DIAGRAMS_DIR / "grasp_box.yaml").read_text()
    assert text.count(old) == count, (old, text.count(old))
    path = tmp_path / name
    path.write_text(text.replace(old, new))
    return path
