"""The report of a skill analysis (:mod:`drake_hds.skills.analysis`): the text that
``drake-hds analyse skill`` and ``compile`` print (:func:`format_sequence`,
:func:`format_competition`), and its figures (the stages, the competition grid, the stages
beside a simulated run's activations).

Apart from the walk because it only reads finished results, and so that the walk, which
``compile`` certifies with, needs neither matplotlib nor the text layout.
"""

from __future__ import annotations

import itertools
import textwrap
from collections.abc import Sequence

import numpy as np

from drake_hds.skills.analysis import (
    METHOD,
    ON_THRESHOLD,
    CompetitionAnalysis,
    SequenceAnalysis,
)


def plot_stages(ax, analysis: SequenceAnalysis) -> None:
    """The walk as a table: one column per stage, one row per child, shaded by f(u) at the
    stage's fixed point and annotated with the child's margin."""
    names = analysis.children
    activation = np.array([s.activation for s in analysis.stages]).T
    ax.imshow(activation, cmap="Greens", vmin=0.0, vmax=1.0, aspect="auto")
    for k, stage in enumerate(analysis.stages):
        for i, child in enumerate(names):
            ax.text(k, i, f"{stage.margins[child]:.2f}", ha="center", va="center", fontsize=8,
                    color="white" if activation[i, k] > 0.6 else "black")
    ax.set_xticks(range(len(analysis.stages)))
    ax.set_xticklabels([f"stage {s.index}" for s in analysis.stages], fontsize=8)
    ax.set_yticks(range(len(names)))
    ax.set_yticklabels(names, fontsize=8)
    stage, child, margin = analysis.smallest_margin
    ax.set_title(f"{analysis.skill}: f(u) per stage (green = on), margins; "
                 f"{analysis.outcome}, smallest margin {margin:.2f}", fontsize=9)


def plot_competition(ax, analysis: CompetitionAnalysis) -> None:
    """The winner at each grid point (one column per point), marked by its margin."""
    names = analysis.children
    on = np.array([q.activation for q in analysis.points]).T
    ax.imshow(on, cmap="Greens", vmin=0.0, vmax=1.0, aspect="auto", interpolation="nearest")
    ax.set_yticks(range(len(names)))
    ax.set_yticklabels(names, fontsize=8)
    ax.set_xlabel(f"grid point (responsibilities in {list(analysis.levels)}, "
                  f"the last child fastest)", fontsize=8)
    ax.set_title(f"{analysis.skill}: f(u) reached from rest; smallest winner margin "
                 f"{analysis.smallest_margin:.2f}", fontsize=9)


def order_disagreements(analysis: SequenceAnalysis, events: dict) -> list[str]:
    """Where a simulation's first "on" events contradict the predicted stages.

    Args:
        analysis: the walk of the skill that ran.
        events: child -> ``{"on": [t, ...], "off": [t, ...]}`` (``summary.json``'s
            ``events`` of ``drake-hds simulate``); children missing from it, or that never
            came on, are not compared (a run may end early).

    Returns:
        One line per contradiction: a child that came on before a child of an earlier stage,
        or one that came on although the walk never switches it on. Empty when they agree;
        children of one stage may come on in either order.
    """
    stage_of = analysis.first_on_stage
    first = {c: events[c]["on"][0] for c in analysis.children
             if c in events and events[c]["on"]}
    problems = [f"{c} came on at {t:.2f} s, but the walk never switches it on"
                for c, t in first.items() if c not in stage_of]
    for a, b in itertools.combinations([c for c in first if c in stage_of], 2):
        if stage_of[a] > stage_of[b]:
            a, b = b, a
        if stage_of[a] < stage_of[b] and first[b] < first[a]:
            problems.append(f"{b} (stage {stage_of[b]}) came on at {first[b]:.2f} s, before "
                            f"{a} (stage {stage_of[a]}) at {first[a]:.2f} s")
    return problems


def figure_stages_beside_simulation(analysis: SequenceAnalysis, t: np.ndarray,
                                    activation: np.ndarray, *, title: str = ""):
    """The walk (:func:`plot_stages`) beside a simulation's activations of the same children.

    Args:
        analysis: the walk.
        t: (K,) sample times [s].
        activation: (N, K) the children's activations f(u) in the simulation, in the order
            of ``analysis.children`` (e.g. ``signals.npz``'s ``"<skill>.child_activation"``).
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(13, 3.6), layout="constrained")
    left, right = fig.subplots(1, 2, width_ratios=[1, 1.3])
    plot_stages(left, analysis)
    stage_of = analysis.first_on_stage
    for name, a in zip(analysis.children, np.asarray(activation), strict=True):
        line, = right.plot(t, a, label=f"{name} (stage {stage_of.get(name, '-')})")
        above = np.flatnonzero(a > ON_THRESHOLD)
        if above.size:
            right.axvline(t[above[0]], color=line.get_color(), linestyle=":", linewidth=0.8)
    right.axhline(ON_THRESHOLD, color="0.6", linewidth=0.8)
    right.set_xlabel("t [s]")
    right.set_ylabel("output f(u)")
    right.set_title(title or f"{analysis.skill}, simulated (dotted: first on)", fontsize=9)
    right.legend(fontsize=7, loc="center right")
    return fig


def figure_skill_analyses(analyses: Sequence[SequenceAnalysis | CompetitionAnalysis]):
    """One panel per analysed skill (:func:`plot_stages` or :func:`plot_competition`)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 2.2 + 2.0 * len(analyses)), layout="constrained")
    axes = fig.subplots(len(analyses), 1, squeeze=False)[:, 0]
    for ax, analysis in zip(axes, analyses, strict=True):
        if isinstance(analysis, SequenceAnalysis):
            plot_stages(ax, analysis)
        else:
            plot_competition(ax, analysis)
    return fig


def _names(names) -> str:
    return ", ".join(names) if names else "none"


def format_competition(analysis) -> str:
    """The human-readable report of a
    :class:`~drake_hds.skills.analysis.CompetitionAnalysis`."""
    names = analysis.children
    levels = ", ".join(f"{v:g}" for v in analysis.levels)
    wins = analysis.wins()
    lines = [
        f"{analysis.skill} (competition of {', '.join(names)})",
        f"  from rest with a_AD = 1, every g = 1, p = 0, for each responsibility in "
        f"{{{levels}}} per child ({len(analysis.points)} points)",
        "  wins: " + ", ".join(f"{c} {wins[c]}" for c in names)
        + f"; none {wins['none']}; several {wins['several']}; tie {wins['tie']}",
        "",
        "  " + "".join(f"{'r(' + c + ')':>{max(len(c) + 3, 7)}} " for c in names)
    ]
    rows = []
    for q in analysis.points:
        r = "".join(f"{v:>{max(len(c) + 3, 7)}.2f} "
                    for c, v in zip(names, q.responsibility, strict=True))
        who = q.winner if q.winner else q.outcome + (f" ({_names(q.on)})" if q.on else "")
        rows.append((r, who, q.smallest_margin))
    width = max(len("winner"), *(len(who) for _, who, _ in rows))
    lines[-1] += f" {'winner':<{width}}  smallest margin"
    lines += [f"  {r} {who:<{width}}  {m:6.3f}" for r, who, m in rows]
    lines += ["", f"  smallest margin of a winner: {analysis.smallest_margin:.3f}"]
    return "\n".join(lines)


def format_sequence(analysis) -> str:
    """The human-readable report of a :class:`~drake_hds.skills.analysis.SequenceAnalysis`."""
    names = analysis.children
    s_lower, s_upper = analysis.fold_stimuli
    memory = {
        "active": "the goals of the children on at the previous stage are reached",
        "latched": "a goal once reached stays reached",
    }[analysis.goal_memory]
    lines = [
        f"{analysis.skill} (sequence of {', '.join(names)})",
        *textwrap.wrap(
            "start: at rest, a_AD = 1, every g = 1, r = 1, p = 0; then each stage sets g = 0 "
            f"for the children on at the one before (goals {analysis.goal_memory}: {memory}). "
            f"Fixed points: {METHOD}. Folds: s_lower = {s_lower:+.4f}, s_upper = "
            f"{s_upper:+.4f}; margin = s - s_lower for a child on, s_upper - s for one off.",
            width=96, initial_indent="  ", subsequent_indent="  ",
        ),
        "",
    ]
    for stage in analysis.stages:
        fp = stage.fixed_point
        reached = [c for c, g in zip(names, stage.goal_distance, strict=True) if g == 0]
        events = ", ".join(f"{e.child} {e.event} ({e.t:.2f} s)" for e in stage.events)
        lines += [
            f"  stage {stage.index}: goals reached: {_names(reached)}",
            f"    events: {events or 'none'}",
            f"    at rest after {stage.settle_time:.1f} s: on {_names(stage.on)}; "
            f"{'stable' if fp.stable else 'UNSTABLE'} (max Re lambda "
            f"{max(fp.eigenvalues.real):+.2f} /s)",
        ]
    width = max(len(c) for c in names)
    lines += ["", "  margins" + " " * (width - 5)
              + "".join(f"  stage {s.index}" for s in analysis.stages)]
    for c in names:
        row = "".join(
            f"  {s.margins[c]:6.2f}{'*' if c in s.on else ' '}" for s in analysis.stages
        )
        lines.append(f"    {c:<{width}}{row}")
    lines.append(f"    ({'*'}: on at that stage)")
    order = []
    for stage in analysis.stages:
        if stage.events:
            order.append(", ".join(f"{e.child} {e.event}" for e in stage.events))
    stage, child, margin = analysis.smallest_margin
    lines += [
        "",
        f"  predicted order: {' | '.join(order) or 'nothing comes on'}",
        f"  smallest margin: {margin:.3f} ({child}, stage {stage})",
    ]
    outcome = {
        "complete": "complete: every child comes on",
        "deadlock": f"DEADLOCK: {_names(analysis.never_on)} never come(s) on",
        "cycle": f"CYCLE: stage {analysis.cycle[1]} repeats stage {analysis.cycle[0]}"
        if analysis.cycle else "CYCLE",
        "tie": "TIE: the network's choice is decided by noise",
    }[analysis.outcome]
    lines.append(f"  outcome: {outcome}")
    if analysis.problems:
        lines.append(f"  goes wrong at stage {analysis.goes_wrong_at}:")
        for q in analysis.problems:
            lines += textwrap.wrap(q.message, width=96, initial_indent="    - ",
                                   subsequent_indent="      ")
    return "\n".join(lines)


__all__ = [
    "figure_skill_analyses",
    "figure_stages_beside_simulation",
    "format_competition",
    "format_sequence",
    "order_disagreements",
    "plot_competition",
    "plot_stages",
]
