"""Diagram graphs: Graphviz source from Drake, and SVG where Graphviz's ``dot`` is installed."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

from drake_hds._io import write_atomically

#: Printed once when ``dot`` is missing.
GRAPHVIZ_HINT = "hint: install Graphviz (e.g. 'apt-get install graphviz') to get diagram.svg"


def write_diagram_graph(
    diagram, dot_path: str | Path, *, max_depth: int | None = None
) -> Path | None:
    """Writes ``diagram.GetGraphvizString(max_depth)`` to ``dot_path`` and, if Graphviz's
    ``dot`` is on the PATH, the SVG next to it. ``max_depth`` None draws every level.

    Returns:
        The SVG path, or None when ``dot`` is not installed (the caller prints
        :data:`GRAPHVIZ_HINT`).

    Raises:
        RuntimeError: if ``dot`` is installed but fails on the graph.
    """
    dot_path = Path(dot_path)
    text = diagram.GetGraphvizString(max_depth=max_depth)
    write_atomically(dot_path, lambda tmp: tmp.write_text(text))
    dot = shutil.which("dot")
    if dot is None:
        return None
    svg_path = dot_path.with_suffix(".svg")

    def render(tmp: Path) -> None:
        result = subprocess.run(
            [dot, "-Tsvg", str(dot_path), "-o", str(tmp)],
            capture_output=True, text=True, check=False, timeout=120,
        )
        if result.returncode != 0:
            raise RuntimeError(f"dot failed on {dot_path}: {result.stderr.strip()}")

    write_atomically(svg_path, render)
    return svg_path
