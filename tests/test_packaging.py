"""The wheel: it carries the package, models/ and diagrams/ (which stay at the top of the
repository), and nothing of the checkout besides; installed, the package finds its models and
specs in itself. The wheel is built from a copy of the checkout (no build isolation, so no
download), with numba caches planted in the copy that must not be shipped."""

from __future__ import annotations

import importlib.util
import os
import re
import shutil
import subprocess
import sys
import textwrap
import zipfile
from importlib import metadata
from pathlib import Path

import pytest

from drake_hds import paths
from drake_hds.robot import SCENES

REPO = Path(__file__).resolve().parents[1]

#: Top-level directories of a checkout that are not sources (environments, builds, runs).
_NOT_SOURCES = {".git", ".venv", "build", "dist", "out", "outputs", "runs", ".pytest_cache",
                ".ruff_cache"}
_GENERATED = ("__pycache__", ".ipynb_checkpoints", "*.egg-info", "*.nbi", "*.nbc", "*.py[cod]")

#: Planted in the copy: what numba's njit(cache=True) and Python write next to the sources.
_PLANTED = ("drake_hds/primitives/__pycache__/kernels.f-1.py311.nbi",
            "drake_hds/primitives/__pycache__/kernels.f-1.py311.1.nbc",
            "drake_hds/__pycache__/paths.cpython-311.pyc",
            "models/__pycache__/stray.nbi",
            "diagrams/__pycache__/stray.cpython-311.pyc")


def _missing_backend() -> str | None:
    """Why the build-system's requirement (setuptools>=77) is not installed here, or None."""
    try:
        version = metadata.version("setuptools")
    except metadata.PackageNotFoundError:
        return "setuptools is not installed"
    match = re.match(r"\d+", version)
    if match is None or int(match[0]) < 77:
        return f"setuptools {version} is older than the build-system's 77"
    return None


def _ignore(directory: str, names: list[str]) -> set[str]:
    """What the copy of the checkout leaves out of ``directory``: generated files anywhere,
    the environments, build products and run outputs at the top."""
    ignored = set(shutil.ignore_patterns(*_GENERATED)(directory, names))
    if Path(directory) == REPO:
        ignored |= _NOT_SOURCES & set(names)
    return ignored


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """The wheel built from a copy of the checkout with generated files planted in it."""
    missing = _missing_backend()
    if missing:
        pytest.skip(f"cannot build the wheel: {missing} (pip install -e '.[test]')")
    tmp = tmp_path_factory.mktemp("wheel")
    source, out = tmp / "source", tmp / "dist"
    shutil.copytree(REPO, source, ignore=_ignore)
    for name in _PLANTED:
        (source / name).parent.mkdir(parents=True, exist_ok=True)
        (source / name).write_bytes(b"generated")
    if importlib.util.find_spec("build") is not None:
        command = [sys.executable, "-m", "build", "--wheel", "--no-isolation", "--outdir",
                   str(out), str(source)]
    else:
        command = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                   "--wheel-dir", str(out), str(source)]
    done = subprocess.run(command, capture_output=True, text=True, cwd=tmp)
    assert done.returncode == 0, f"{' '.join(command)}:\n{done.stdout}\n{done.stderr}"
    (built,) = out.glob("drake_hds-*.whl")
    return built


@pytest.fixture(scope="module")
def names(wheel) -> set[str]:
    with zipfile.ZipFile(wheel) as archive:
        return set(archive.namelist())


def _tracked(*directories: str) -> list[str]:
    """The files git tracks under ``directories`` of the checkout (skips without git)."""
    try:
        done = subprocess.run(["git", "-C", str(REPO), "ls-files", *directories],
                              capture_output=True, text=True, check=True)
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    return done.stdout.split()


def test_the_wheel_ships_the_models(names):
    shipped = {"package.xml", "README.md", "wam/wam7.sdf", "barrett_hand/bh280.sdf",
               *(f"scenes/{file}" for file in SCENES.values())}
    assert {f"drake_hds/models/{name}" for name in shipped} <= names


def test_the_wheel_ships_the_specs_and_scenarios(names):
    shipped = {"grasp_box.yaml", "precedence/frontal.yaml", "scenarios/undisturbed.yaml",
               *(f"scenarios/{p.name}" for p in (REPO / "diagrams" / "scenarios").glob("*.yaml"))}
    assert {f"drake_hds/diagrams/{name}" for name in shipped} <= names


def test_every_tracked_model_spec_and_scenario_is_shipped(names):
    """The package-data globs of pyproject.toml miss none of models/ and diagrams/."""
    missing = {f for f in _tracked("models", "diagrams") if f"drake_hds/{f}" not in names}
    assert not missing, f"not in the wheel (widen [tool.setuptools.package-data]): {missing}"


def test_every_module_of_the_checkout_is_shipped(names):
    """pyproject.toml lists the packages (see there): a new sub-package must be added to it."""
    modules = {p.relative_to(REPO).as_posix() for p in (REPO / "drake_hds").rglob("*.py")
               if "__pycache__" not in p.parts}
    missing = modules - names
    assert not missing, f"not in the wheel (add to [tool.setuptools] packages): {missing}"


def _dist_info(names: set[str]) -> str:
    (record,) = (n for n in names if re.fullmatch(r"drake_hds-[^/]+\.dist-info/RECORD", n))
    return record.removesuffix("RECORD")


def test_the_wheel_ships_nothing_else(names):
    """No tests, notebooks, docs or benchmarks, and none of the planted caches."""
    outside = {n for n in names if not n.startswith(("drake_hds/", _dist_info(names)))}
    assert not outside
    generated = {n for n in names if "__pycache__" in n or n.endswith((".nbi", ".nbc", ".pyc"))}
    assert not generated


def test_the_wheel_declares_the_command(wheel, names):
    with zipfile.ZipFile(wheel) as archive:
        entry_points = archive.read(f"{_dist_info(names)}entry_points.txt").decode()
    assert "drake-hds = drake_hds.cli:main" in entry_points


def test_the_unpacked_wheel_loads_its_own_models_and_specs(wheel, tmp_path):
    """As pip installs it (unzipped): imported from another directory, the package takes the
    models and specs it carries, and Drake builds every scene from them."""
    site = tmp_path / "site"
    with zipfile.ZipFile(wheel) as archive:
        archive.extractall(site)
    script = textwrap.dedent(f"""
        from pathlib import Path

        from pydrake.systems.framework import DiagramBuilder

        import drake_hds
        from drake_hds import paths
        from drake_hds.robot import SCENES, add_robot_scene, resolve_scene_file

        site = Path({str(site)!r}).resolve()
        assert Path(drake_hds.__file__).resolve().is_relative_to(site), drake_hds.__file__
        assert paths.MODELS_DIR == site / "drake_hds" / "models", paths.MODELS_DIR
        assert paths.DIAGRAMS_DIR == site / "drake_hds" / "diagrams", paths.DIAGRAMS_DIR
        assert paths.find_skill_spec("grasp_box.yaml").is_relative_to(site)
        assert (paths.SCENARIOS_DIR / "undisturbed.yaml").is_file()
        for scene in SCENES:
            assert resolve_scene_file(scene).is_relative_to(paths.MODELS_DIR)
            add_robot_scene(DiagramBuilder(), scene=scene)
    """)
    # PYTHONPATH comes before site-packages and the editable install's finder.
    env = {**os.environ, "PYTHONPATH": str(site)}
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          cwd=tmp_path, env=env)
    assert done.returncode == 0, done.stderr


def test_models_dir_holds_the_package_and_the_scenes_load_from_it():
    from pydrake.multibody.parsing import PackageMap
    from pydrake.systems.framework import DiagramBuilder

    from drake_hds.robot import MODELS_DIR, add_robot_scene, resolve_scene_file

    assert MODELS_DIR == paths.MODELS_DIR
    assert (paths.MODELS_DIR / "package.xml").is_file()
    package_map = PackageMap()
    package_map.AddPackageXml(str(paths.MODELS_DIR / "package.xml"))
    assert Path(package_map.GetPath("drake_hds")) == paths.MODELS_DIR
    scene_file = resolve_scene_file("book_upright")
    assert scene_file == paths.MODELS_DIR / "scenes" / SCENES["book_upright"]
    scene = add_robot_scene(DiagramBuilder(), scene="book_upright")
    for instance in ("arm", "hand", "book", "table"):
        assert scene.plant.HasModelInstanceNamed(instance)


def test_shipped_specs_are_found_from_any_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert paths.find_skill_spec("grasp_box.yaml") == paths.DIAGRAMS_DIR / "grasp_box.yaml"
    assert paths.SCENARIOS_DIR == paths.DIAGRAMS_DIR / "scenarios"
    assert (paths.SCENARIOS_DIR / "undisturbed.yaml").is_file()
