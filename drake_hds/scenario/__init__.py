"""Scenarios: what to simulate (scene, start state, skill, disturbances, configs) and running it.

One room per job, each importing only the rooms before it:

- :mod:`~drake_hds.scenario.config`: the schema (:class:`Scenario`, :class:`ObjectStart`,
  :class:`StopWhen`), its validation, and the lookup of the shipped files
  (:func:`load_scenario`, :func:`override_scenario`, :data:`DEFAULT_SCENARIO`);
- :mod:`~drake_hds.scenario.build`: the station and the hierarchy as one Diagram
  (:func:`build_scenario_diagram`, :class:`ScenarioDiagram`);
- :mod:`~drake_hds.scenario.summary`: the logged signals and the summary of a run
  (:func:`collect_signals`, :func:`summarize`);
- :mod:`~drake_hds.scenario.figures`: the figures of a run (:func:`draw_figures`,
  :func:`write_figures`, titled by :func:`run_title`);
- :mod:`~drake_hds.scenario.run`: the start state, the simulator and its stop rule, and
  :func:`run_scenario`, which builds, simulates and writes a run.

The architecture's plan had the run before the summary (config -> build -> run -> summary);
here the summary comes first, because the run's stop rule (``stop_when``) checks the
summary's own conditions (the object's height, the fingers touching it) while it runs, and
the run writes the summary: the summary reads a finished run and never starts one.

Every public name is importable from here, as from the one module this package was.
"""

from drake_hds.paths import DIAGRAMS_DIR, SCENARIOS_DIR
from drake_hds.progress import ProgressBar
from drake_hds.scenario.build import (
    ScenarioDiagram,
    build_scenario_diagram,
    effective_controller_config,
    scenario_disturbances,
    scenario_target,
    spec_target,
)
from drake_hds.scenario.config import (
    CONTACT_MODELS,
    CONTACT_SURFACE_REPRESENTATIONS,
    DEFAULT_SCENARIO,
    DEFAULT_TIME_STEP,
    SPEC_OVERRIDE_PREFIX,
    STOP_CHECK_PERIOD,
    ObjectStart,
    Scenario,
    StopWhen,
    default_scene,
    ensure_valid,
    load_scenario,
    load_scenario_spec,
    override_scenario,
    resolve_scenario,
    resolve_skill_spec,
)
from drake_hds.scenario.figures import draw_figures, run_title, write_figures
from drake_hds.scenario.run import (
    START_PENETRATION_TOLERANCE,
    initialize_context,
    make_simulator,
    reference_activations,
    run_scenario,
    simulate,
)
from drake_hds.scenario.summary import (
    OBSTACLE_PREFIX,
    PREDICTED_COST_RISE,
    collect_signals,
    completed_skill,
    fingers_touching,
    grasping_primitives,
    object_height,
    obstacle_distances,
    summarize,
)

__all__ = [
    "CONTACT_MODELS",
    "CONTACT_SURFACE_REPRESENTATIONS",
    "DEFAULT_SCENARIO",
    "DEFAULT_TIME_STEP",
    "DIAGRAMS_DIR",
    "OBSTACLE_PREFIX",
    "PREDICTED_COST_RISE",
    "SCENARIOS_DIR",
    "SPEC_OVERRIDE_PREFIX",
    "START_PENETRATION_TOLERANCE",
    "STOP_CHECK_PERIOD",
    "ObjectStart",
    "ProgressBar",
    "Scenario",
    "ScenarioDiagram",
    "StopWhen",
    "build_scenario_diagram",
    "collect_signals",
    "completed_skill",
    "default_scene",
    "effective_controller_config",
    "ensure_valid",
    "draw_figures",
    "fingers_touching",
    "grasping_primitives",
    "initialize_context",
    "load_scenario",
    "make_simulator",
    "object_height",
    "obstacle_distances",
    "override_scenario",
    "reference_activations",
    "resolve_scenario",
    "load_scenario_spec",
    "resolve_skill_spec",
    "run_scenario",
    "run_title",
    "scenario_disturbances",
    "scenario_target",
    "simulate",
    "spec_target",
    "summarize",
    "write_figures",
]
