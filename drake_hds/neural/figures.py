"""Figures of the neuron dynamics: the phase plot of the paper's Fig. 2 and a bifurcation
diagram. Pure matplotlib on the analysis results; nothing is drawn at import."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import matplotlib
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from drake_hds.neural.analysis import NeuronParams, bifurcation_stimuli, neuron_fixed_points

#: The stimuli of the phase plots, as in the paper's Fig. 2.
DEFAULT_STIMULI = (-2.0, -1.0, 0.0, 1.0, 2.0)


def plot_phase(
    ax: Axes,
    neuron: NeuronParams,
    stimuli: Sequence[float] = DEFAULT_STIMULI,
    u_range: tuple[float, float] = (-4.5, 4.5),
) -> None:
    """du/dt against u for each stimulus; stable fixed points black, unstable red (Fig. 2)."""
    u = np.linspace(*u_range, 901)
    for k, s in enumerate(stimuli):
        color = matplotlib.colormaps["viridis"](k / max(len(stimuli) - 1, 1))
        ax.plot(u, neuron.rate(u, s) / neuron.tau, color=color, label=f"s = {s:g}")
        for point in neuron_fixed_points(neuron, s):
            ax.plot(
                point.u, 0.0, "o", color="black" if point.stable else "red",
                markersize=5, zorder=3,
            )
    ax.axhline(0.0, color="0.6", linewidth=0.8)
    ax.set_xlabel("potential u")
    ax.set_ylabel("du/dt [1/s]")
    ax.set_title(
        f"h = {neuron.h:g}, w0 = {neuron.w0:g}, beta = {neuron.beta:g}, kappa = {neuron.kappa:g}"
    )
    ax.legend(fontsize="small")


def plot_bifurcation(
    ax: Axes, neuron: NeuronParams, s_range: tuple[float, float] = (-3.0, 3.0), num: int = 241
) -> None:
    """Fixed points against stimulus: stable black, unstable red; folds marked by lines."""
    stable, unstable = [], []
    for s in np.linspace(*s_range, num):
        for point in neuron_fixed_points(neuron, s):
            (stable if point.stable else unstable).append((s, point.u))
    if stable:
        ax.plot(*np.array(stable).T, ".", color="black", markersize=2, label="stable")
    if unstable:
        ax.plot(*np.array(unstable).T, ".", color="red", markersize=2, label="unstable")
    for s in bifurcation_stimuli(neuron):
        ax.axvline(s, color="0.5", linestyle="--", linewidth=0.8)
        ax.annotate(f"{s:.4f}", (s, ax.get_ylim()[1]), ha="center", va="bottom", fontsize=8)
    ax.set_xlabel("stimulus s")
    ax.set_ylabel("fixed point u*")
    ax.legend(fontsize="small", loc="upper left")


def figure_phase_and_bifurcation(
    neuron: NeuronParams, stimuli: Sequence[float] = DEFAULT_STIMULI
) -> Figure:
    """Phase plot and bifurcation diagram of one neuron, side by side."""
    fig = Figure(figsize=(11, 4.2), layout="constrained")
    ax_phase, ax_bif = fig.subplots(1, 2)
    plot_phase(ax_phase, neuron, stimuli)
    plot_bifurcation(ax_bif, neuron)
    return fig


def figure_fig2(
    neuron: NeuronParams | None = None,
    kappas: Sequence[float] = (0.0, 0.1),
    stimuli: Sequence[float] = DEFAULT_STIMULI,
) -> Figure:
    """The paper's Fig. 2: phase plots for each kappa side by side, bifurcation diagrams below.

    ``neuron`` gives h, w0, beta and tau (default: the paper's values); kappa is varied.
    """
    neuron = NeuronParams() if neuron is None else neuron
    fig = Figure(figsize=(5.5 * len(kappas), 8), layout="constrained")
    axes = fig.subplots(2, len(kappas), squeeze=False)
    for k, kappa in enumerate(kappas):
        variant = dataclasses.replace(neuron, kappa=kappa)
        plot_phase(axes[0, k], variant, stimuli)
        plot_bifurcation(axes[1, k], variant)
    return fig
