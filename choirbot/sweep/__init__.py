"""Sweeps: hundreds of runs of a scenario, on Dask, into one table (``docs/sweeps.md``).

    choirbot sweep choirbot_examples/sweeps/formation_seeds.yaml

Its modules, in the order a sweep goes through them: ``spec`` (the sweep file, checked,
and the runs it makes), ``version`` (the code's version, in every run's key),
``engine`` (the runs on a Dask cluster, local or not), ``worker`` (one run in a worker
process, on :func:`choirbot.runner.run`), ``table`` (the rows, Parquet and CSV) and
``plots``. Dask is imported only when a sweep runs.
"""
