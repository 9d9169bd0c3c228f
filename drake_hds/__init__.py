"""drake_hds: robot skills from movement primitives coordinated by hierarchical dynamical systems.

An implementation on Drake of "Adaptive Movement Sequences and Predictive Decisions based on
Hierarchical Dynamical Systems". The library is organised in floors, one room (package or
module) per job; a floor imports only the floors below it, and no package imports another's
private names (``tests/test_architecture.py`` checks both, and that there is no import
circle). From the top:

- ``drake_hds.cli``: the ``drake-hds`` command, the argparse of every sub-command.
- ``drake_hds.tune``: CMA-ES on named parameters for robustness, over sweeps' draws.
- ``drake_hds.sweep``, ``drake_hds.bench``: Monte Carlo trials on Dask; the hierarchy against
  its physics floor. ``drake_hds.learning``: a sequence skill's weights imitated from a
  demonstration.
- ``drake_hds.scenario``: a run, room by room: config -> build -> summary -> figures -> run.
- ``drake_hds.prediction``: the look-ahead, on its own copy of the hierarchy.
- ``drake_hds.skills``: the skill spec, its graph, the one build of a hierarchy, the stage
  walk of a skill (``analysis``, ``report``) and the weights from precedence (``compile``).
- ``drake_hds.coordination``: the behaviour-tree baseline.
- ``drake_hds.control``: task-space inverse dynamics (Eq. 2).
- ``drake_hds.neural``, ``drake_hds.primitives``, ``drake_hds.robot``, ``drake_hds.outputs``,
  ``drake_hds.disturbances``: neuron math (Eq. 3-4), the ActivationDynamics system (Eq. 5-12)
  and its fixed-point analysis; movement primitives and their task coordinates; the Barrett
  WAM + BarrettHand plant and scenes from ``models/``; metrics, figures, diagram rendering;
  pushes and friction changes.
- At the bottom: ``errors``, ``paths``, ``progress`` (the one progress display), ``kernel``,
  ``instrument`` and the library's private plumbing ``_io`` (atomic files) and ``_yaml``
  (typed YAML with overrides).
"""

__version__ = "0.1.0"
