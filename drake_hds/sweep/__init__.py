"""Monte Carlo sweeps of a scenario on Dask distributed (``drake-hds sweep``).

- :mod:`drake_hds.sweep.plan`: :func:`~drake_hds.sweep.plan.make_plan` reads the options into
  a :class:`~drake_hds.sweep.plan.SweepPlan`, whose ``runs()`` draws each trial's values from
  (seed, trial index) alone and validates every trial's scenario before a run starts;
- :mod:`drake_hds.sweep.runner`: :func:`~drake_hds.sweep.runner.run_sweep` runs the trials
  as Dask tasks (:func:`~drake_hds.sweep.runner.run_trial`) on a LocalCluster or at a
  scheduler's address, the client writing each record as its task completes;
- :mod:`drake_hds.sweep.records`: ``sweep.json`` and ``trials.jsonl``
  (:class:`~drake_hds.sweep.records.TrialRecords`), so that a rerun completes a sweep and
  never mixes two;
- :mod:`drake_hds.sweep.report`: :func:`~drake_hds.sweep.report.write_report`, success rates
  with Wilson intervals, binned along each varied key, time distributions, failure causes.

The package imports nothing itself, so that ``drake-hds`` starts without Dask or matplotlib.
"""
