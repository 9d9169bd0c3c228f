"""Importing a script of benchmarks/ (not a package) in a test."""

import importlib.util
import sys
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType


def load_benchmark(repo_root: Path, name: str) -> Iterator[ModuleType]:
    """Yields benchmarks/<name>.py as a module, registered in sys.modules while in use (a
    dataclass looks its module up there while the module executes)."""
    spec = importlib.util.spec_from_file_location(name, repo_root / "benchmarks" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    try:
        spec.loader.exec_module(module)
        yield module
    finally:
        del sys.modules[spec.name]
