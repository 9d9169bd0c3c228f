"""Figures of a skill run in the style of the paper's Fig. 5 (and Fig. 6)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure


def figure_skill_signals(
    t: np.ndarray,
    *,
    names: Sequence[str],
    goal_distance: np.ndarray,
    stimulus: np.ndarray,
    potential: np.ndarray,
    activation: np.ndarray,
    object_height: np.ndarray | None = None,
    title: str = "",
) -> Figure:
    """Fig. 5: object height; goal distances; stimuli; potentials; outputs of one AD's neurons.

    One panel per row on a shared time axis; one line per child (``names``).

    Args:
        t: (K,) times [s].
        goal_distance, stimulus, potential, activation: (N, K) per child of the AD.
        object_height: (K,) height of the object's lowest point above the table [m], or None.
    """
    rows = [
        ("goal distance g", goal_distance),
        ("stimulus s", stimulus),
        ("potential u", potential),
        ("output f(u)", activation),
    ]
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
