"""Skills as hierarchical activation dynamics (paper Section III, Fig. 3).

- :mod:`drake_hds.skills.spec`: the declarative skill spec (``diagrams/*.yaml``) and
  :func:`load_skill_spec`.
- :mod:`drake_hds.skills.builder`: :func:`add_skill_hierarchy`, which turns a spec and a robot
  scene into task coordinates, primitives, activation dynamics and the Eq. 2 controller.
- :mod:`drake_hds.skills.grasp`: :func:`build_grasp_diagram` / :func:`run_grasp`, the smallest
  complete run (scene, hierarchy, a step of the root activation, loggers).
"""

from drake_hds.skills.builder import (
    ActivationOr,
    BookSituation,
    PrimitiveSignals,
    SkillHierarchy,
    add_skill_hierarchy,
)
from drake_hds.skills.grasp import (
    GraspRun,
    build_grasp_diagram,
    default_simulator_config,
    run_grasp,
)
from drake_hds.skills.spec import (
    PrimitivePart,
    PrimitiveSpec,
    SkillEntry,
    SkillSpec,
    load_skill_spec,
    validate_skill_spec,
)

__all__ = [
    "ActivationOr",
    "BookSituation",
    "GraspRun",
    "PrimitivePart",
    "PrimitiveSignals",
    "PrimitiveSpec",
    "SkillEntry",
    "SkillHierarchy",
    "SkillSpec",
    "add_skill_hierarchy",
    "build_grasp_diagram",
    "default_simulator_config",
    "load_skill_spec",
    "run_grasp",
    "validate_skill_spec",
]
