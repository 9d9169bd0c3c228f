"""Figures of a skill run in the style of the paper's Fig. 5 (and Fig. 6)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure


def figure_skill_signals(
    t: np.ndarray,
    *,
    names: Sequence[str],
    goal_distance: np.ndarray,
    stimulus: np.ndarray | None,
    potential: np.ndarray | None,
    activation: np.ndarray,
    object_height: np.ndarray | None = None,
    title: str = "",
) -> Figure:
    """Fig. 5: object height; goal distances; stimuli; potentials; outputs of one AD's neurons.

    One panel per row on a shared time axis; one line per child (``names``).

    Args:
        t: (K,) times [s].
        goal_distance, stimulus, potential, activation: (N, K) per child of the AD;
            stimulus and potential None for a coordinator without them (a behaviour
            tree): their rows are left out.
        object_height: (K,) height of the object's lowest point above the table [m], or None.
    """
    rows = [
        ("goal distance g", goal_distance),
        ("stimulus s", stimulus),
        ("potential u", potential),
        ("output f(u)" if potential is not None else "activation", activation),
    ]
    rows = [(label, data) for label, data in rows if data is not None]
    n_rows = len(rows) + (object_height is not None)
    fig = Figure(figsize=(8, 1.9 * n_rows + 0.6), layout="constrained")
    axes = fig.subplots(n_rows, 1, sharex=True, squeeze=False)[:, 0]
    k = 0
    if object_height is not None:
        axes[0].plot(t, np.asarray(object_height) * 100.0, color="black")
        axes[0].set_ylabel("object height\n[cm]")
        k = 1
    for ax, (label, data) in zip(axes[k:], rows, strict=True):
        data = np.atleast_2d(data)
        for name, series in zip(names, data, strict=True):
            ax.plot(t, series, label=name)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[k].legend(fontsize="small", ncol=min(len(names), 5), loc="upper right")
    axes[-1].set_xlabel("time [s]")
    if title:
        fig.suptitle(title)
    return fig


def figure_activations(
    t: np.ndarray, activations: Mapping[str, np.ndarray], *, title: str = ""
) -> Figure:
    """Fig. 6: the activations of many MPs and ADs in one panel each group."""
    fig = Figure(figsize=(8, 3.2), layout="constrained")
    ax = fig.subplots()
    for name, series in activations.items():
        ax.plot(t, series, label=name)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("activation")
    ax.set_ylim(-0.05, 1.05)
    ax.legend(fontsize="small", ncol=3)
    ax.grid(True, alpha=0.3)
    if title:
        ax.set_title(title)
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
        activation: (N, K) their outputs f(u).
        stimulus_terms: (T, N, K) their stimulus terms, in the order of ``term_names``, or
            None.
        first_collision_time: (K,) the time into the horizon of the first predicted contact
            [s] (inf: none), drawn on a second axis of the C panel; or None.
    """
    names = list(names)
    n = len(names) if stimulus_terms is not None else 0
    fig = Figure(figsize=(8, 2.0 * (2 + n) + 0.6), layout="constrained")
    axes = fig.subplots(2 + n, 1, sharex=True, squeeze=False)[:, 0]
    ax = axes[0]
    ax.plot(t, predicted_cost, color="black", label="C")
    ax.set_ylabel("predicted\ncost C")
    ax.set_ylim(-0.05, 1.05)
    ax.grid(True, alpha=0.3)
    if first_collision_time is not None:
        first = np.where(np.isfinite(first_collision_time), first_collision_time, np.nan)
        twin = ax.twinx()
        twin.plot(t, first, color="tab:red", linestyle=":", label="first predicted contact")
        twin.set_ylabel("first contact\nin [s]", color="tab:red")
        twin.set_ylim(0.0, max(1.0, float(np.nanmax(first)) if np.isfinite(first).any()
                               else 1.0))
        twin.legend(fontsize="small", loc="center right")
    ax.legend(fontsize="small", loc="upper right")
    ax = axes[1]
    for name, series in zip(names, np.atleast_2d(activation), strict=True):
        ax.plot(t, series, label=name)
    ax.set_ylabel("output f(u)")
    ax.set_ylim(-0.05, 1.05)
    ax.legend(fontsize="small", loc="upper right")
    ax.grid(True, alpha=0.3)
    terms = np.asarray(stimulus_terms) if n else np.zeros((0, 0))
    for i, (ax, name) in enumerate(zip(axes[2:], names[:n], strict=True)):
        positive = np.where(terms[:, i] > 0.0, terms[:, i], 0.0)
        negative = np.where(terms[:, i] < 0.0, terms[:, i], 0.0)
        colors = [f"C{j}" for j in range(len(term_names))]
        ax.stackplot(t, positive, colors=colors, labels=list(term_names), alpha=0.8)
        ax.stackplot(t, negative, colors=colors, alpha=0.8)
        ax.plot(t, terms[:, i].sum(axis=0), color="black", linewidth=1.0, label="stimulus s")
        ax.set_ylabel(f"{name}\nstimulus terms")
        ax.grid(True, alpha=0.3)
        if i == 0:
            ax.legend(fontsize="x-small", ncol=4, loc="lower left")
    axes[-1].set_xlabel("time [s]")
    if title:
        fig.suptitle(title)
    return fig


def figure_disturbance_response(
    t: np.ndarray,
    *,
    primitive_activations: Mapping[str, np.ndarray],
    skill_activations: Mapping[str, np.ndarray],
    disturbance_time: float | None = None,
    object_height: np.ndarray | None = None,
    title: str = "",
) -> Figure:
    """Fig. 6: the activations of the movement primitives (green) and of the skills (red)
    against time, the disturbance marked, and the object's height.

    Args:
        t: (K,) times [s].
        primitive_activations, skill_activations: name -> (K,) activation.
        disturbance_time: when the disturbance started [s], or None.
        object_height: (K,) height of the object's lowest point above the table [m], or None.
    """
    rows = 2 + (object_height is not None)
    fig = Figure(figsize=(8, 2.4 * rows + 0.6), layout="constrained")
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    groups = (("movement primitives", primitive_activations, "Greens"),
              ("skills", skill_activations, "Reds"))
    for ax, (label, activations, cmap) in zip(axes, groups, strict=False):
        colors = colormaps[cmap](np.linspace(0.45, 0.95, max(1, len(activations))))
        for (name, series), color in zip(activations.items(), colors, strict=False):
            ax.plot(t, series, color=color, label=name)
            on = np.flatnonzero(np.diff((np.asarray(series) > 0.5).astype(int)) > 0)
            for k in on:  # label each rise through 0.5 where it happens
                ax.annotate(name, (t[k + 1], 0.5), fontsize="x-small", color=color,
                            rotation=90, va="bottom")
        ax.set_ylabel(f"{label}\nactivation")
        ax.set_ylim(-0.05, 1.05)
        ax.grid(True, alpha=0.3)
    if object_height is not None:
        axes[2].plot(t, np.asarray(object_height) * 100.0, color="black")
        axes[2].set_ylabel("object height\n[cm]")
        axes[2].grid(True, alpha=0.3)
    if disturbance_time is not None:
        for ax in axes:
            ax.axvline(disturbance_time, color="tab:blue", linestyle="--", linewidth=1.0)
        axes[0].annotate("disturbance", (disturbance_time, 1.0), fontsize="small",
                         color="tab:blue", ha="right", va="top", rotation=90)
    axes[-1].set_xlabel("time [s]")
    if title:
        fig.suptitle(title)
    return fig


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
    from the hand): the prediction errors p of the sequence's primitives, their activations,
    and the object's height, with each disturbance's window shaded.

    Args:
        t: (K,) times [s].
        prediction_errors, activations: primitive name -> (K,) p and activation, in the
            sequence's order (the same names in both).
        object_height: (K,) height of the object's lowest point above the table [m].
        disturbance_windows: (start, end) of each disturbance [s].
    """
    fig = Figure(figsize=(8, 7.8), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    colors = dict(zip(activations, colormaps["tab10"](np.arange(len(activations)) % 10),
                      strict=True))
    for name, series in prediction_errors.items():
        axes[0].plot(t, series, color=colors[name], label=name)
    axes[0].set_ylabel("prediction error p")
    for name, series in activations.items():
        axes[1].plot(t, series, color=colors[name], label=name)
        on = np.flatnonzero(np.diff((np.asarray(series) > 0.5).astype(int)) > 0)
        for k in on[1:]:  # mark every re-entry: a second or later rise through 0.5
            axes[1].annotate(f"{name} again", (t[k + 1], 0.5), fontsize="x-small",
                             color=colors[name], rotation=90, va="bottom")
    axes[1].set_ylabel("activation")
    axes[1].legend(loc="upper left", fontsize="small", ncol=2)
    axes[2].plot(t, np.asarray(object_height) * 100.0, color="black")
    axes[2].set_ylabel("object height\n[cm]")
    for ax in axes[:2]:
        ax.set_ylim(-0.05, 1.05)
    for ax in axes:
        ax.grid(True, alpha=0.3)
        for start, end in disturbance_windows:
            ax.axvspan(start, end, color="tab:blue", alpha=0.12, linewidth=0)
    if disturbance_windows:
        axes[0].annotate("disturbance", (disturbance_windows[0][0], 1.0), fontsize="small",
                         color="tab:blue", ha="left", va="top")
    axes[-1].set_xlabel("time [s]")
    if title:
        fig.suptitle(title)
    return fig
