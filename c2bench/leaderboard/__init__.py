"""The benchmark leaderboard: experiment files, sweeps of ``c2 run``, and their report.

* :mod:`~c2bench.leaderboard.experiment`: the experiment-file schema (groups of runs) and the
  sweep directory's layout
* :mod:`~c2bench.leaderboard.runner`: the sweep (local processes or Ray), lock, skip and
  resume, progress, interruption
* :mod:`~c2bench.leaderboard.sweep_status`: how far a sweep is and the time left
  (``c2 bench run --dry-run``)
* :mod:`~c2bench.leaderboard.reading`: the run directories under a root, checked
* :mod:`~c2bench.leaderboard.aggregate`: the runs grouped into tables (re-exports the model's
  and the analyses' names)
* :mod:`~c2bench.leaderboard.model`: the report's dataclasses
* :mod:`~c2bench.leaderboard.analyses`: one module per part of a table (returns, the paper's
  table, budget, beta, probe, ablations, retrain, return terms, normalised scores) and the
  registry of added analyses
* :mod:`~c2bench.leaderboard.plots`: the figures
* :mod:`~c2bench.leaderboard.views`: LEADERBOARD.md, results.json, results.csv
  (:mod:`~c2bench.leaderboard.render` re-exports their names)
* :mod:`~c2bench.leaderboard.report`: reading, aggregating, drawing and writing in one call
* :mod:`~c2bench.leaderboard.stats`: mean/std, Welch's t-test, IQM with a bootstrap CI
* :mod:`~c2bench.leaderboard.paper_table`: the paper's results table and ablations as data
* :mod:`~c2bench.leaderboard.cli`: ``c2 bench run`` / ``c2 bench report``

The package imports nothing itself, so that ``c2`` builds its parser without loading scipy.
"""
