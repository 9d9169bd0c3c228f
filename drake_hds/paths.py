"""Where the project's shipped files are: the models of ``models/`` and the skill specs and
scenarios of ``diagrams/``.

Both directories sit at the top of the repository. A wheel carries them inside the package as
``drake_hds/models`` and ``drake_hds/diagrams`` (``pyproject.toml``); a checkout (a clean clone,
an editable install) has them beside the package directory. :func:`_shipped_dir` takes the
package's copy if there is one, else the checkout's.

Drake opens the models by file name (the Parser's PackageMap, the model directives), so these
are real filesystem paths: this assumes the package is installed unzipped, as pip installs a
wheel, not imported from a zip archive.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from drake_hds.errors import InputError


def _shipped_dir(name: str) -> Path:
    """The directory ``name`` shipped with the package (a wheel's), else the checkout's."""
    installed = resources.files("drake_hds") / name
    if isinstance(installed, Path) and installed.is_dir():
        return installed.resolve()
    return Path(__file__).resolve().parents[1] / name


#: The robot and scene models (SDF), their ``package.xml`` (``package://drake_hds/...``) and
#: the scenes' model directives (``scenes/*.dmd.yaml``).
MODELS_DIR: Path = _shipped_dir("models")
#: The project's declarative skill hierarchies and scenarios.
DIAGRAMS_DIR: Path = _shipped_dir("diagrams")
SCENARIOS_DIR: Path = DIAGRAMS_DIR / "scenarios"
#: The shipped precedence relations of ``drake-hds compile``.
PRECEDENCE_DIR: Path = DIAGRAMS_DIR / "precedence"
#: Shipped demonstrations of ``drake-hds learn sequence``.
DEMONSTRATIONS_DIR: Path = DIAGRAMS_DIR / "demonstrations"


def find_shipped(name_or_path: str | Path, directory: Path, *, key: str, what: str) -> Path:
    """A file: a path, or a file name in ``directory`` (a shipped file, found from any
    directory). Raises InputError naming ``key`` and ``what`` was expected if there is none."""
    path = Path(name_or_path)
    if not path.is_absolute() and not path.is_file():
        path = directory / name_or_path
    if not path.is_file():
        raise InputError(f"{key}: expected {what} in {directory} or a path, "
                         f"got {str(name_or_path)!r}")
    return path


def find_skill_spec(name_or_path: str | Path, *, key: str = "skill_spec") -> Path:
    """A skill spec file: a path, or a file name in ``diagrams/`` (a shipped spec, found from
    any directory). Raises InputError naming ``key`` if there is none."""
    return find_shipped(name_or_path, DIAGRAMS_DIR, key=key, what="a skill spec file")


def find_demonstration(name_or_path: str | Path, *, key: str = "DEMO") -> Path:
    """A demonstration file: a path, or a file name in ``diagrams/demonstrations/``."""
    return find_shipped(name_or_path, DEMONSTRATIONS_DIR, key=key, what="a demonstration")


def find_precedence(name_or_path: str | Path, *, key: str = "PRECEDENCE") -> Path:
    """A precedence file: a path, or a file name in ``diagrams/precedence/``."""
    return find_shipped(name_or_path, PRECEDENCE_DIR, key=key, what="a precedence file")


__all__ = ["DEMONSTRATIONS_DIR", "DIAGRAMS_DIR", "MODELS_DIR", "PRECEDENCE_DIR",
           "SCENARIOS_DIR", "find_demonstration", "find_precedence", "find_shipped",
           "find_skill_spec"]
