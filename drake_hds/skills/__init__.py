"""Skills as hierarchical activation dynamics (paper Section III, Fig. 3).

- :mod:`drake_hds.skills.spec`: the declarative skill spec (``diagrams/*.yaml``) and
  :func:`load_skill_spec`.
- :mod:`drake_hds.skills.builder`: :func:`add_skill_hierarchy`, which turns a spec and a robot
  scene into task coordinates, primitives, activation dynamics and the Eq. 2 controller.
- :mod:`drake_hds.skills.lean`: :func:`BuildSkillHierarchyDiagram`, the same hierarchy as one
  sub-Diagram whose MPs and ADs are SymbolicVectorSystems of the same equations (the fast
  path that scenarios run by default), with a state vector to copy and restore.
- :mod:`drake_hds.skills.compile`: :func:`compile_precedence`, a sequence skill's W_i and W_g
  from precedence relations, certified by the stage walk of
  :mod:`drake_hds.neural.skill_analysis`.

A complete run (scene, hierarchy, the root activation, loggers, simulation and results) is
:mod:`drake_hds.scenario`.
"""

from drake_hds.skills.builder import (
    ActivationOr,
    BodySituation,
    PrimitiveSignals,
    SkillHierarchy,
    add_skill_hierarchy,
)
from drake_hds.skills.compile import (
    CompiledSkill,
    PrecedenceSpec,
    compile_precedence,
    load_precedence,
)
from drake_hds.skills.lean import (
    BuildSkillHierarchyDiagram,
    SkillHierarchyDiagram,
    StateBlock,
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
    "BodySituation",
    "BuildSkillHierarchyDiagram",
    "CompiledSkill",
    "PrecedenceSpec",
    "PrimitivePart",
    "PrimitiveSignals",
    "PrimitiveSpec",
    "SkillEntry",
    "SkillHierarchy",
    "SkillHierarchyDiagram",
    "SkillSpec",
    "StateBlock",
    "add_skill_hierarchy",
    "compile_precedence",
    "load_precedence",
    "load_skill_spec",
    "validate_skill_spec",
]
