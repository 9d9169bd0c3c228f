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


def gated_grasp_box(tmp_path: Path) -> Path:
    """grasp_box.yaml with ``gate_children: true`` in the three sequence skills (the skills
    with w_c = 0): their primitives get the skill's activation times their neuron's output."""
    return edited_grasp_box(tmp_path, "    w_c: 0.0\n", "    w_c: 0.0\n    gate_children: true\n",
                            count=3, name="grasp_box_gated.yaml")
