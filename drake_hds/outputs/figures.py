"""Figures of a skill run in the style of the paper's Fig. 5, 6 and 7.

Every figure reads the same way: each panel's legend stands to the right of its axes, off
the data; every line has its own colour and style in its panel (:func:`line_styles`) and a
legend entry, with no text written over the data; activations and outputs f(u) are drawn
on the fixed range [0, 1] (padded by 0.05), so a skill that never runs is a flat line at 0
and not a full-height rise of noise; an object's height axis spans at least
:data:`MIN_HEIGHT_SPAN_CM`; a panel is drawn only for a series that exists; and the
figures' constrained layout keeps every label inside the figure.
"""

from __future__ import annotations

import textwrap
from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.figure import Figure

#: The y range of an activation or an output f(u): [0, 1] with a margin.
UNIT_RANGE = (-0.05, 1.05)
#: The least span of an object-height axis [cm]: a height that changes by less (an object
#: that stays on the table) is drawn flat instead of magnifying numerical noise.
MIN_HEIGHT_SPAN_CM = 5.0
#: Characters per line of a figure's title before it wraps (an 8 inch wide figure).
TITLE_WIDTH = 80
#: The colour of a disturbance's mark.
DISTURBANCE_COLOR = "0.35"

_LINESTYLES = ("-", "--", ":", "-.")


def line_styles(n: int) -> list[tuple[tuple[float, float, float, float], str]]:
    """(colour, linestyle) for ``n`` lines of one panel, no two alike: the ten colours of
    the qualitative map tab10, solid; past ten the same colours dashed, then dotted, then
    dash-dotted."""
    colors = colormaps["tab10"].colors
    return [(tuple(colors[i % 10]) + (1.0,), _LINESTYLES[(i // 10) % len(_LINESTYLES)])
            for i in range(n)]


def wrap_title(text: str, width: int = TITLE_WIDTH) -> str:
    """``text`` broken into lines of at most ``width`` characters (between words; a word
    longer than that is broken)."""
    return "\n".join(textwrap.wrap(text, width=width, break_on_hyphens=False)) if text else ""


def _legend_right(ax: Axes, handles=None, labels=None, *, fontsize: str = "small") -> None:
    """The panel's legend to the right of its axes, its top level with theirs."""
    if handles is None:
        handles, labels = ax.get_legend_handles_labels()
    if not handles:
        return
    ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.01, 1.0),
              borderaxespad=0.0, fontsize=fontsize, frameon=False)


def _plot_height(ax: Axes, t: np.ndarray, object_height: np.ndarray) -> None:
    """The object's height [m] in cm, on an axis at least :data:`MIN_HEIGHT_SPAN_CM` tall."""
    height = np.asarray(object_height, dtype=float) * 100.0
    ax.plot(t, height, color="black")  # the only line of its panel: its y label names it
    ax.set_ylabel("object height\n[cm]")
    finite = height[np.isfinite(height)]
    if finite.size:
        low, high = float(finite.min()), float(finite.max())
        if high - low < MIN_HEIGHT_SPAN_CM:
            # Flat (e.g. an object that stays on the table): its level, a little above the
            # axis' bottom.
            low -= 0.05 * MIN_HEIGHT_SPAN_CM
            ax.set_ylim(low, low + MIN_HEIGHT_SPAN_CM)
    ax.grid(True, alpha=0.3)


def _mark_disturbances(axes: Sequence[Axes], windows: Sequence[tuple[float, float]]) -> None:
    """Each disturbance's window shaded in every panel, labelled in the first panel's
    legend."""
    for i, ax in enumerate(axes):
        for k, (start, end) in enumerate(windows):
            ax.axvspan(start, end, color=DISTURBANCE_COLOR, alpha=0.18, linewidth=0,
                       label="disturbance" if i == 0 and k == 0 else None)


def _finish(fig: Figure, axes: Sequence[Axes], title: str) -> Figure:
    axes[-1].set_xlabel("time [s]")
    if title:
        fig.suptitle(wrap_title(title))
    return fig


def figure_skill_signals(
    t: np.ndarray,
    *,
    names: Sequence[str],
    goal_distance: np.ndarray,
    stimulus: np.ndarray | None,
    potential: np.ndarray | None,
    activation: np.ndarray,
    object_height: np.ndarray | None = None,
    disturbance_windows: Sequence[tuple[float, float]] = (),
    title: str = "",
) -> Figure:
    """Fig. 5: object height; goal distances; stimuli; potentials; outputs of one AD's neurons.

    One panel per row on a shared time axis; one line per child (``names``), its colour the
    same in every row and named in the legend right of the first row of the children.

    Args:
        t: (K,) times [s].
        goal_distance, stimulus, potential, activation: (N, K) per child of the AD;
            stimulus and potential None for a coordinator without them (a behaviour
            tree): their rows are left out. The activation row is drawn on [0, 1].
        object_height: (K,) height of the object's lowest point above the table [m], or None.
        disturbance_windows: (start, end) of each disturbance [s], shaded.
    """
    rows = [
        ("goal distance g", goal_distance),
        ("stimulus s", stimulus),
        ("potential u", potential),
        ("output f(u)" if potential is not None else "activation", activation),
    ]
    rows = [(label, data) for label, data in rows if data is not None]
    n_rows = len(rows) + (object_height is not None)
    fig = Figure(figsize=(8, 1.9 * n_rows + 0.8), layout="constrained")
    axes = fig.subplots(n_rows, 1, sharex=True, squeeze=False)[:, 0]
    k = 0
    if object_height is not None:
        _plot_height(axes[0], t, object_height)
        k = 1
    styles = line_styles(len(names))
    for ax, (label, data) in zip(axes[k:], rows, strict=True):
        data = np.atleast_2d(data)
        for name, series, (color, style) in zip(names, data, styles, strict=True):
            ax.plot(t, series, color=color, linestyle=style, label=name)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[-1].set_ylim(*UNIT_RANGE)
    _mark_disturbances(axes, disturbance_windows)
    if object_height is not None and disturbance_windows:
        _legend_right(axes[0])
    _legend_right(axes[k])
    return _finish(fig, axes, title)


def figure_activations(
    t: np.ndarray, activations: Mapping[str, np.ndarray], *, title: str = ""
) -> Figure:
    """Fig. 6: the activations of many MPs and ADs in one panel, on [0, 1]."""
    fig = Figure(figsize=(8, 3.2), layout="constrained")
    ax = fig.subplots()
    for (name, series), (color, style) in zip(activations.items(),
                                              line_styles(len(activations)), strict=True):
        ax.plot(t, series, color=color, linestyle=style, label=name)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("activation")
    ax.set_ylim(*UNIT_RANGE)
    ax.grid(True, alpha=0.3)
    _legend_right(ax)
    if title:
        fig.suptitle(wrap_title(title))
    return fig


def figure_predicted_cost(
    t: np.ndarray,
    *,
    predicted_cost: np.ndarray,
    names: Sequence[str],
    activation: np.ndarray,
    stimulus_terms: np.ndarray | None = None,
    term_names: Sequence[str] = (),
    first_collision_time: np.ndarray | None = None,
    title: str = "",
) -> Figure:
    """Fig. 7: the predicted cost C; the activations of competing skills; and, per skill, its
    stimulus broken down into the terms of Eq. 5-10, stacked (not for a coordinator without
    stimulus, the behaviour tree: ``stimulus_terms`` None).

    Args:
        t: (K,) times [s].
        predicted_cost: (K,) C in [0, 1].
        names: the N skills shown (e.g. Frontal and Top).
        activation: (N, K) their outputs f(u), drawn on [0, 1].
        stimulus_terms: (T, N, K) their stimulus terms, in the order of ``term_names``, or
            None.
        first_collision_time: (K,) the time into the horizon of the first predicted contact
            [s] (inf: none), drawn on a second axis of the C panel where some contact was
            predicted; or None.
    """
    names = list(names)
    n = len(names) if stimulus_terms is not None else 0
    fig = Figure(figsize=(8, 2.0 * (2 + n) + 0.8), layout="constrained")
    axes = fig.subplots(2 + n, 1, sharex=True, squeeze=False)[:, 0]
    ax = axes[0]
    ax.plot(t, predicted_cost, color="black", label="C")
    ax.set_ylabel("predicted\ncost C")
    ax.set_ylim(*UNIT_RANGE)
    ax.grid(True, alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    first = (None if first_collision_time is None else
             np.asarray(first_collision_time, dtype=float))
    if first is not None and np.isfinite(first).any():
        first = np.where(np.isfinite(first), first, np.nan)
        twin = ax.twinx()
        # Dotted, with a dot per sample: a contact may be predicted for a few samples only.
        twin.plot(t, first, color="tab:red", linestyle=":", marker=".", markersize=3,
                  label="first predicted contact")
        twin.set_ylabel("first contact\nin [s]", color="tab:red")
        twin.set_ylim(0.0, 1.05 * max(1.0, float(np.nanmax(first))))
        more, more_labels = twin.get_legend_handles_labels()
        handles, labels = handles + more, labels + more_labels
        # The legend right of the C panel, beyond the twin axis' labels.
        ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.12, 1.0),
                  borderaxespad=0.0, fontsize="small", frameon=False)
    else:
        _legend_right(ax, handles, labels)
    ax = axes[1]
    for name, series, (color, style) in zip(names, np.atleast_2d(activation),
                                            line_styles(len(names)), strict=True):
        ax.plot(t, series, color=color, linestyle=style, label=name)
    ax.set_ylabel("output f(u)")
    ax.set_ylim(*UNIT_RANGE)
    ax.grid(True, alpha=0.3)
    _legend_right(ax)
    terms = np.asarray(stimulus_terms) if n else np.zeros((0, 0))
    term_colors = [color for color, _ in line_styles(len(term_names))]
    for i, (ax, name) in enumerate(zip(axes[2:], names[:n], strict=True)):
        positive = np.where(terms[:, i] > 0.0, terms[:, i], 0.0)
        negative = np.where(terms[:, i] < 0.0, terms[:, i], 0.0)
        ax.stackplot(t, positive, colors=term_colors, labels=list(term_names), alpha=0.8)
        ax.stackplot(t, negative, colors=term_colors, alpha=0.8)
        ax.plot(t, terms[:, i].sum(axis=0), color="black", linewidth=1.0, label="stimulus s")
        ax.set_ylabel(f"{name}\nstimulus terms")
        ax.grid(True, alpha=0.3)
        if i == 0:
            _legend_right(ax, fontsize="x-small")
    return _finish(fig, axes, title)


def figure_disturbance_response(
    t: np.ndarray,
    *,
    primitive_activations: Mapping[str, np.ndarray],
    skill_activations: Mapping[str, np.ndarray],
    disturbance_time: float | None = None,
    disturbance_windows: Sequence[tuple[float, float]] = (),
    object_height: np.ndarray | None = None,
    title: str = "",
) -> Figure:
    """Fig. 6: the activations of the movement primitives and of the skills against time,
    each panel's lines named in its legend, the disturbance marked, and the object's height.

    Args:
        t: (K,) times [s].
        primitive_activations, skill_activations: name -> (K,) activation, on [0, 1].
        disturbance_time: when the first disturbance started [s] (a dashed line), or None.
        disturbance_windows: (start, end) of each disturbance [s], shaded.
        object_height: (K,) height of the object's lowest point above the table [m], or None.
    """
    rows = 2 + (object_height is not None)
    fig = Figure(figsize=(8, 2.6 * rows + 0.8), layout="constrained")
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    groups = (("movement primitives", primitive_activations),
              ("skills", skill_activations))
    for ax, (label, activations) in zip(axes, groups, strict=False):
        for (name, series), (color, style) in zip(
                activations.items(), line_styles(len(activations)), strict=True):
            ax.plot(t, series, color=color, linestyle=style, label=name)
        ax.set_ylabel(f"{label}\nactivation")
        ax.set_ylim(*UNIT_RANGE)
        ax.grid(True, alpha=0.3)
    if object_height is not None:
        _plot_height(axes[2], t, object_height)
    _mark_disturbances(axes, disturbance_windows)
    if disturbance_time is not None:
        for i, ax in enumerate(axes):
            ax.axvline(disturbance_time, color=DISTURBANCE_COLOR, linestyle="--",
                       linewidth=1.0, label="disturbance starts" if i == 0 else None)
    for ax in axes[:2]:
        _legend_right(ax)
    return _finish(fig, axes, title)


def figure_sequence_reentry(
    t: np.ndarray,
    *,
    prediction_errors: Mapping[str, np.ndarray],
    activations: Mapping[str, np.ndarray],
    object_height: np.ndarray,
    disturbance_windows: Sequence[tuple[float, float]] = (),
    title: str = "",
) -> Figure:
    """A sequence that re-enters an earlier stage (paper Section IV-B, e.g. the book slipping
    from the hand): the prediction errors p of the sequence's primitives, their activations
    (every re-entry, a second or later rise through 0.5, marked by a triangle of the
    primitive's colour) and the object's height, with each disturbance's window shaded.

    Args:
        t: (K,) times [s].
        prediction_errors, activations: primitive name -> (K,) p and activation, in the
            sequence's order (the same names in both); the activations drawn on [0, 1].
        object_height: (K,) height of the object's lowest point above the table [m].
        disturbance_windows: (start, end) of each disturbance [s].
    """
    fig = Figure(figsize=(8, 7.8), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    styles = dict(zip(activations, line_styles(len(activations)), strict=True))
    for name, series in prediction_errors.items():
        color, style = styles[name]
        axes[0].plot(t, series, color=color, linestyle=style, label=name)
    axes[0].set_ylabel("prediction error p")
    for name, series in activations.items():
        color, style = styles[name]
        axes[1].plot(t, series, color=color, linestyle=style, label=name)
        on = np.flatnonzero(np.diff((np.asarray(series) > 0.5).astype(int)) > 0)
        if on.size > 1:  # every re-entry: a second or later rise through 0.5
            axes[1].plot(t[on[1:] + 1], np.full(on.size - 1, 0.5), linestyle="none",
                         marker="v", markersize=8, color=color, label=f"{name} again")
    axes[1].set_ylabel("activation")
    _plot_height(axes[2], t, object_height)
    for ax in axes[:2]:
        ax.set_ylim(*UNIT_RANGE)
        ax.grid(True, alpha=0.3)
    _mark_disturbances(axes, disturbance_windows)
    for ax in axes[:2]:
        _legend_right(ax)
    return _finish(fig, axes, title)
