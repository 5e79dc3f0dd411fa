"""Monte Carlo robustness campaigns on dask.distributed (issue 6).

Modules (one idea each):

- :mod:`~vfa.sim.campaign.spec` - the campaign spec (TOML) and its validation
- :mod:`~vfa.sim.campaign.distributions` - parameter laws, per-(seed, run, name) streams
- :mod:`~vfa.sim.campaign.overrides` - sampled parameters -> scenario record
- :mod:`~vfa.sim.campaign.adapter` - one run through the vfa simulator (python / compiled)
- :mod:`~vfa.sim.campaign.job`, :mod:`~vfa.sim.campaign.watchdog` - a run on a worker,
  never raising; per-run wall-clock timeout
- :mod:`~vfa.sim.campaign.execute` - LocalCluster / external scheduler, retries, resume
- :mod:`~vfa.sim.campaign.journal`, :mod:`~vfa.sim.campaign.progress` - JSON-lines journal
  (strictly validated on resume), progress bar
- :mod:`~vfa.sim.campaign.identity` - campaign identity (content hashes of spec, scenario
  file, tables, code), ``campaign.json``, resume refusals, the per-directory lock
- :mod:`~vfa.sim.campaign.interrupt` - Ctrl-C: workers ignore the terminal's SIGINT, the
  parent stops promptly
- :mod:`~vfa.sim.campaign.results`, :mod:`~vfa.sim.campaign.report`,
  :mod:`~vfa.sim.campaign.plots`, :mod:`~vfa.sim.campaign.stats` - Parquet/CSV table,
  summary.json / report.md, plots, Wilson interval; :mod:`~vfa.sim.campaign.write` - the
  write step calling them in order (results does not call report or plots)
- :mod:`~vfa.sim.campaign.cli` - ``vfa campaign``; :mod:`~vfa.sim.campaign.bench` - benchmark
- :mod:`~vfa.sim.campaign.synthetic` - a cheap stand-in runner for the mechanics tests
"""
