"""The graph of a skill hierarchy: who activates whom, and how each reads its parents.

:class:`HierarchyGraph` is computed once from a :class:`~drake_hds.skills.SkillSpec`; the one
build (:mod:`drake_hds.skills.build`) wires the systems by it, for the live run, the
predictor's copy and every tool.
"""

from __future__ import annotations

from dataclasses import dataclass

from drake_hds.interface import ActivationInput
from drake_hds.skills.spec import PrimitivePart, PrimitiveSpec, SkillSpec


def part_name(mp_name: str, mp_spec: PrimitiveSpec, part: PrimitivePart) -> str:
    """The task name of a primitive's part: the primitive's own name when it has one part,
    else ``<primitive>.<part>``."""
    return mp_name if len(mp_spec.parts) == 1 else f"{mp_name}.{part.name}"


@dataclass(frozen=True)
class HierarchyGraph:
    """Parents, children and parts of a skill hierarchy.

    Attributes:
        spec: the spec it was made from.
        root: the root skill, whose activation the caller drives.
        skills: every skill, in the spec's order.
        primitives: every primitive, in the spec's order.
        children: skill -> its children (primitives or skills), in neuron order.
        parents: child -> the (skill, neuron index) of each skill that lists it, in the
            spec's order; the root has none.
        parts: primitive -> the task names of its parts (see :func:`part_name`).
    """

    spec: SkillSpec
    root: str
    skills: tuple[str, ...]
    primitives: tuple[str, ...]
    children: dict[str, tuple[str, ...]]
    parents: dict[str, tuple[tuple[str, int], ...]]
    parts: dict[str, tuple[str, ...]]

    @classmethod
    def FromSpec(cls, spec: SkillSpec) -> HierarchyGraph:
        """The graph of a validated spec."""
        parents: dict[str, list[tuple[str, int]]] = {}
        for skill, entry in spec.skills.items():
            for i, child in enumerate(entry.children):
                parents.setdefault(child, []).append((skill, i))
        return cls(
            spec=spec,
            root=spec.root,
            skills=tuple(spec.skills),
            primitives=tuple(spec.primitives),
            children={s: tuple(e.children) for s, e in spec.skills.items()},
            parents={c: tuple(p) for c, p in parents.items()},
            parts={m: tuple(part_name(m, s, p) for p in s.parts)
                   for m, s in spec.primitives.items()},
        )

    def top_down(self) -> list[str]:
        """The skills with each after every skill that lists it (the root first)."""
        order, placed = [], set()
        waiting = list(self.skills)
        while waiting:
            ready = [s for s in waiting
                     if all(parent in placed for parent, _ in self.parents.get(s, ()))]
            if not ready:
                raise ValueError(f"HierarchyGraph: the skills {waiting} form a cycle")
            order += ready
            placed.update(ready)
            waiting = [s for s in waiting if s not in placed]
        return order

    def activation_inputs(self, name: str) -> list[ActivationInput]:
        """How the primitive or skill ``name`` reads its activation: element i of each parent
        skill's ``child_activation`` (input ``<parent>.child_activation``); the root reads one
        input ``activation``, which the caller drives."""
        if name == self.root:
            return [ActivationInput()]
        return [ActivationInput(f"{skill}.child_activation", len(self.children[skill]), i)
                for skill, i in self.parents[name]]


__all__ = ["HierarchyGraph", "part_name"]
