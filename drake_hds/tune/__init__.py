"""Tuning a scenario's or skill spec's parameters for robustness with CMA-ES (``drake-hds tune``).

- :mod:`drake_hds.tune.plan`: :func:`~drake_hds.tune.plan.make_tune_plan` reads the options
  into a :class:`~drake_hds.tune.plan.TunePlan`: the ``--param`` box, the population size, the
  generations the budget buys and every candidate's and held-out run, drawn as ``sweep``
  draws its trials (:class:`drake_hds.sweep.plan.SweepPlan`);
- :mod:`drake_hds.tune.search`: :func:`~drake_hds.tune.search.run_tune` asks optuna's
  CMA-ES sampler for each generation's candidates (the study in ``study.db``), runs their
  trials on Dask (:func:`drake_hds.sweep.runner.run_on_client`), tells each score, then runs
  the best and the starting parameters on the held-out draws;
- :mod:`drake_hds.tune.report`: the score (:func:`~drake_hds.tune.report.score`), the
  held-out comparison with Wilson intervals, ``report.json``, ``report.md`` and
  ``best.yaml``.

The package imports nothing itself, so that ``drake-hds`` starts without Dask or optuna.
"""
