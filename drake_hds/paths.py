"""Where the project's declarative files are: the skill specs and scenarios of ``diagrams/``."""

from __future__ import annotations

from pathlib import Path

from drake_hds.errors import InputError

#: The project's declarative skill hierarchies and scenarios.
DIAGRAMS_DIR: Path = Path(__file__).resolve().parents[1] / "diagrams"
SCENARIOS_DIR: Path = DIAGRAMS_DIR / "scenarios"


def find_skill_spec(name_or_path: str | Path, *, key: str = "skill_spec") -> Path:
    """A skill spec file: a path, or a file name in ``diagrams/`` (a shipped spec, found from
    any directory). Raises InputError naming ``key`` if there is none."""
    path = Path(name_or_path)
    if not path.is_absolute() and not path.is_file():
        path = DIAGRAMS_DIR / name_or_path
    if not path.is_file():
        raise InputError(
            f"{key}: expected a skill spec file in {DIAGRAMS_DIR} or a path, "
            f"got {str(name_or_path)!r}"
        )
    return path


__all__ = ["DIAGRAMS_DIR", "SCENARIOS_DIR", "find_skill_spec"]
