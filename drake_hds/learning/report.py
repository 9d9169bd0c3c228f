"""What ``drake-hds learn sequence`` writes: the spec fragment of the learned skill, the
report (JSON) and the figure of demonstrated against learned activations."""

from __future__ import annotations

import textwrap

import numpy as np

from drake_hds.learning.demonstration import OFF_LEVEL, ON_LEVEL
from drake_hds.learning.sequence import LearnedSequence


def _matrix(key: str, M) -> list[str]:
    indent = " " * (len(key) + 7)
    rows = [", ".join(f"{float(w):.6g}" for w in row) for row in M]
    lines = [f"    {key}: [[{rows[0]}]" + ("," if len(rows) > 1 else "]")]
    for k, row in enumerate(rows[1:], start=1):
        lines.append(f"{indent}[{row}]" + ("," if k < len(rows) - 1 else "]"))
    return lines


def format_sequence_fragment(result: LearnedSequence, *, source: str = "") -> str:
    """The spec fragment ``skills: {<skill>: {children, W_i, W_g, tau}}`` with a header
    that gives the demonstration, the fit and the certificate."""
    p, a = result.params, result.analysis
    lines = textwrap.wrap(
        f"The activation dynamics of {result.skill}, learned by `drake-hds learn sequence` "
        f"from {source or result.demonstration.source}: W_i, W_g and tau fitted to the "
        f"demonstrated on/off times (largest error {result.max_error * 1000:.1f} ms), from "
        f"compile's weights for the relations:", width=96, initial_indent="# ",
        subsequent_indent="# ")
    lines += [f"#   {r}" for r in result.relations]
    if a is not None and a.stages:
        stage, child, margin = a.smallest_margin
        order = " | ".join(", ".join(f"{e.child} {e.event}" for e in s.events)
                           for s in a.stages if s.events)
        lines += textwrap.wrap(
            f"Stage walk (goals {a.goal_memory}): {order}. Smallest margin {margin:.3f} "
            f"({child}, stage {stage}); floor {result.margin:g}.", width=96,
            initial_indent="# ", subsequent_indent="# ")
    lines += [
        "# Merge it over a skill spec: simulate --fragment FILE, or spec_fragments: in a "
        "scenario.",
        "skills:",
        f"  {result.skill}:",
        f"    children: [{', '.join(p.children)}]",
        *_matrix("W_i", p.W_i),
        *_matrix("W_g", p.W_g),
        f"    tau: [{', '.join(f'{float(t):.6g}' for t in p.tau)}]",
    ]
    return "\n".join(lines) + "\n"


def _number(x):
    if x is None:
        return None
    return None if not np.isfinite(x) else round(float(x), 6)


def sequence_report(result: LearnedSequence) -> dict:
    """The report as a JSON-ready dict: the events (demonstrated, learned, compile's start,
    error in s), the parameters (initial, learned, bounds), the cost, the solver, the
    relations, the stage walk's margins and the certificate."""
    a = result.analysis
    walk = None
    if a is not None:
        stage, child, margin = a.smallest_margin if a.stages else (None, None, None)
        walk = {
            "outcome": a.outcome,
            "order": [[f"{e.child} {e.event}" for e in s.events] for s in a.stages],
            "smallest_margin": {"stage": stage, "child": child, "margin": _number(margin)},
            "margins": [{c: _number(m) for c, m in s.margins.items()} for s in a.stages],
        }
    return {
        "skill": result.skill,
        "demonstration": result.demonstration.source,
        "relations": list(result.relations),
        "events": [{"child": e.child, "event": e.event, "demonstrated": _number(e.demonstrated),
                    "learned": _number(e.learned), "initial": _number(e.initial),
                    "error": _number(e.error)} for e in result.events],
        "max_abs_error": _number(result.max_error),
        "parameters": {name: {"initial": _number(v[0]), "learned": _number(v[1]),
                              "bounds": [v[2], v[3]]}
                       for name, v in result.parameters.items()},
        "cost": {"initial": _number(result.cost[0]), "learned": _number(result.cost[1])},
        "solver": result.solver,
        "walk": walk,
        "margin_floor": result.margin,
        "certified": result.ok,
        "refusals": list(result.refusals),
    }


def figure_sequence(result: LearnedSequence):
    """Demonstrated against learned (and compile's) activations, one row per child, with the
    goal distances the rollout ran with: a matplotlib Figure."""
    from matplotlib.figure import Figure

    demo = result.demonstration
    grid = result.rollouts.get("grid", demo)
    n = len(demo.children)
    fig = Figure(figsize=(8, 1.4 * n + 0.8), layout="constrained")
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)
    for i, (child, ax) in enumerate(zip(demo.children, axes[:, 0], strict=True)):
        e = demo.times[child]
        if demo.activation is not None:
            ax.plot(demo.t, demo.activation[i], color="k", lw=1.5, label="demonstrated")
        else:
            end = e.off if e.off is not None else grid.t[-1]
            ax.axvspan(e.on, end, color="0.85", label="demonstrated on")
        ax.plot(grid.t, grid.g[i], color="tab:green", lw=0.8, ls=":", label="g")
        ax.plot(grid.t, np.asarray(result.rollouts["initial"][i], dtype=float),
                color="tab:blue", lw=1, ls="--", label="compile's start")
        ax.plot(grid.t, np.asarray(result.rollouts["learned"][i], dtype=float),
                color="tab:red", lw=1.5, label="learned")
        for level in (ON_LEVEL, OFF_LEVEL):
            ax.axhline(level, color="0.6", lw=0.5)
        ax.set_ylim(-0.05, 1.05)
        ax.set_ylabel(child, rotation=0, ha="right", va="center")
    axes[0, 0].legend(loc="upper right", fontsize=7, ncol=4)
    axes[0, 0].set_title(f"{result.skill}: demonstrated and learned activations "
                         f"(largest event error {result.max_error * 1000:.1f} ms)")
    axes[-1, 0].set_xlabel("t [s]")
    return fig


__all__ = ["figure_sequence", "format_sequence_fragment", "sequence_report"]
