"""Coordinators of the movement primitives other than the activation dynamics.

:mod:`drake_hds.coordination.behaviour_tree`: a reactive behaviour tree (py_trees) that
drives the same primitives through their activation inputs, the baseline the activation
dynamics are compared against.
"""

from drake_hds.coordination.behaviour_tree import (
    COORDINATORS,
    BehaviourTree,
    BehaviourTreeConfig,
    BehaviourTreeCoordinator,
    Stage,
    StageSpec,
    TreeSpec,
    load_tree_spec,
    tree_file,
)

__all__ = [
    "COORDINATORS",
    "BehaviourTree",
    "BehaviourTreeConfig",
    "BehaviourTreeCoordinator",
    "Stage",
    "StageSpec",
    "TreeSpec",
    "load_tree_spec",
    "tree_file",
]
