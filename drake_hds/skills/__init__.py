"""Skills as hierarchical activation dynamics (paper Section III, Fig. 3).

- :mod:`drake_hds.skills.spec`: the declarative skill spec (``diagrams/*.yaml``) and
  :func:`load_skill_spec`.
- :mod:`drake_hds.skills.graph`: :class:`HierarchyGraph`, who activates whom.
- :mod:`drake_hds.skills.build`: :func:`BuildSkillHierarchyDiagram`, the one build: task
  kinematics, primitives, activation dynamics (or a behaviour tree) and the Eq. 2 controller
  as one sub-Diagram, with a state vector to copy and restore; :func:`add_skill_hierarchy`
  adds it to a builder with the robot scene.
- :mod:`drake_hds.skills.compile`: :func:`compile_precedence`, a sequence skill's W_i and W_g
  from precedence relations, certified by the stage walk of
  :mod:`drake_hds.skills.analysis`.

A complete run (scene, hierarchy, the root activation, loggers, simulation and results) is
:mod:`drake_hds.scenario`.
"""

from drake_hds.skills.build import (
    BuildSkillHierarchyDiagram,
    SkillHierarchyDiagram,
    StateBlock,
    add_skill_hierarchy,
)
from drake_hds.skills.compile import (
    CompiledSkill,
    PrecedenceSpec,
    compile_precedence,
    load_precedence,
)
from drake_hds.skills.graph import HierarchyGraph
from drake_hds.skills.situation import BodySituation
from drake_hds.skills.spec import (
    PrimitivePart,
    PrimitiveSpec,
    SkillEntry,
    SkillSpec,
    load_skill_spec,
    merge_fragment,
    validate_skill_spec,
)

__all__ = [
    "BodySituation",
    "BuildSkillHierarchyDiagram",
    "CompiledSkill",
    "HierarchyGraph",
    "PrecedenceSpec",
    "PrimitivePart",
    "PrimitiveSpec",
    "SkillEntry",
    "SkillSpec",
    "SkillHierarchyDiagram",
    "StateBlock",
    "add_skill_hierarchy",
    "compile_precedence",
    "load_precedence",
    "load_skill_spec",
    "merge_fragment",
    "validate_skill_spec",
]
