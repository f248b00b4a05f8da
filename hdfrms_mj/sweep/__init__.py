"""Parameter and Monte-Carlo sweeps on Ray: ``hdfrms sweep FILE.toml --out DIR``.

- :mod:`hdfrms_mj.sweep.spec`: the sweep file (a base scenario and its axes), validated and
  expanded into runs; :mod:`hdfrms_mj.sweep.axes`, :mod:`hdfrms_mj.sweep.presets`,
  :mod:`hdfrms_mj.sweep.scenario`: the axes, preset parameters by TOML path, one run's data.
- :mod:`hdfrms_mj.sweep.runner`: ``run_one(spec) -> row``, one run through the Python API.
- :mod:`hdfrms_mj.sweep.engine`: Ray (local or a cluster), chunked tasks, retries, progress.
- :mod:`hdfrms_mj.sweep.store`: rows written atomically, ``--resume``, ``results.csv``.
- :mod:`hdfrms_mj.sweep.report`: ``summary.md``, the heatmap and the box plots.
- :mod:`hdfrms_mj.sweep.bench`: the engine's throughput (the command: hdfrms_mj/sweep_cli.py);
  :mod:`hdfrms_mj.sweep.cases`: named scenarios through the engine (`hdfrms table4`).

Ray is optional (``pip install "hdfrms-mj[sweep]"``); only the engine imports it (and
:mod:`hdfrms_mj.sweep.cases`, to run without it where it is missing).
"""
