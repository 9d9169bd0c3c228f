"""The figures of a run (:func:`write_figures`), drawn by :mod:`drake_hds.outputs.figures`
from the signals and the summary.

Here and not in :mod:`drake_hds.outputs`, which knows no scenario: this is the glue that
picks, for each skill of the built diagram, the signals its figure shows.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from drake_hds.outputs import metrics
from drake_hds.scenario.build import ScenarioDiagram

if TYPE_CHECKING:  # matplotlib is imported when a figure is drawn
    from matplotlib.figure import Figure


def run_title(name: str, overrides: Sequence[str] = ()) -> str:
    """What a run's figures are titled by: the scenario's ``name`` and, if any, the
    ``--set`` overrides it was loaded with, in order (``undisturbed (--set duration=4,
    spec.skills.Top.w_p=0)``)."""
    return f"{name} (--set {', '.join(overrides)})" if overrides else name


def write_figures(built: ScenarioDiagram, signals: dict[str, np.ndarray], summary: dict,
                  out_dir: Path, *, overrides: Sequence[str] = ()) -> None:
    """The run's figures (see :func:`~drake_hds.scenario.run.run_scenario`) from its signals
    and summary, titled by :func:`run_title` of the scenario's name and ``overrides``: the
    files of :func:`draw_figures`."""
    from drake_hds._io import write_atomically

    for name, fig in draw_figures(built, signals, summary, overrides=overrides).items():
        write_atomically(out_dir / name, lambda tmp, fig=fig: fig.savefig(tmp, dpi=110))


def draw_figures(built: ScenarioDiagram, signals: dict[str, np.ndarray], summary: dict, *,
                 overrides: Sequence[str] = ()) -> dict[str, Figure]:
    """File name -> figure of each figure of a run (:func:`write_figures`)."""
    from drake_hds.neural.neuron import STIMULUS_TERM_NAMES
    from drake_hds.outputs.figures import (
        figure_disturbance_response,
        figure_predicted_cost,
        figure_sequence_reentry,
        figure_skill_signals,
    )

    figures: dict[str, Figure] = {}
    run = run_title(built.scenario.name, overrides)
    windows = [tuple(w) for w in summary["disturbance_windows"]]
    for name, skill in built.spec.skills.items():
        children = list(skill.children)
        fig = figure_skill_signals(
            signals["t"],
            names=children,
            goal_distance=np.array([signals[f"{c}.g"] for c in children]),
            stimulus=signals.get(f"{name}.stimulus"),
            potential=signals.get(f"{name}.potential"),
            activation=signals[f"{name}.child_activation"],
            object_height=signals["object.height"],
            disturbance_windows=windows,
            title=f"{run}: {name}",
        )
        figures[f"{name}.png"] = fig
    if built.scenario.disturbances:
        spec = built.spec
        fig = figure_disturbance_response(
            signals["t"],
            primitive_activations={n: signals[f"{n}.activation"] for n in spec.primitives},
            skill_activations={n: signals[f"{n}.activation"] for n in spec.skills
                               if n != spec.root},
            disturbance_time=summary["disturbance_time"],
            disturbance_windows=windows,
            object_height=signals["object.height"],
            title=f"{run}: activations",
        )
        figures["activations.png"] = fig
    for name, skill in built.spec.skills.items():
        children = list(skill.children)
        if skill.aggregation != "sequence" or not metrics.reentry_count(
                summary["events"], {name: children}):
            continue
        fig = figure_sequence_reentry(
            signals["t"],
            prediction_errors={c: signals[f"{c}.p"] for c in children},
            activations={c: signals[f"{c}.activation"] for c in children},
            object_height=signals["object.height"],
            disturbance_windows=windows,
            title=f"{run}: {name} re-enters its sequence",
        )
        figures[f"{name}.reentry.png"] = fig
    if "predicted_cost" in signals:
        for name, skill in built.spec.skills.items():
            terms = signals.get(f"{name}.stimulus_terms")
            # The ADs: every skill that C inhibits; the tree: the root, whose skills C blocks.
            if (skill.w_c == 0.0) if terms is not None else (name != built.spec.root):
                continue
            fig = figure_predicted_cost(
                signals["t"],
                predicted_cost=signals["predicted_cost"],
                first_collision_time=signals["predicted_first_collision_time"],
                names=list(skill.children),
                activation=signals[f"{name}.child_activation"],
                stimulus_terms=terms,
                term_names=STIMULUS_TERM_NAMES,
                title=f"{run}: predicted cost and {name}",
            )
            figures[f"{name}.predicted_cost.png"] = fig
    return figures
