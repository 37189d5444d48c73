"""``mavreact campaign``: many real flights (missions x controllers x estimators x sensors x seeds),
each flown as ``mavreact fly`` flies it, spread over a Dask cluster, one table and one report at
the end.

- :mod:`.spec`: the TOML spec, checked whole before anything runs (one line per problem), and
  the runs it names, in spec order (a run's index and id never depend on the order runs finish);
- :mod:`.run`: one run, on a worker: a machine-wide reserved instance, ``mavreact fly`` at
  ``--speed max`` in its own process, its ``summary.json`` read into one row;
- :mod:`.engine`: the Dask client (a ``LocalCluster`` of one single-threaded worker process
  per core, or the cluster at ``--scheduler``), results written as they finish, the progress bar;
- :mod:`.table` and :mod:`.report`: the rows as CSV (and Parquet with pyarrow) and the report.

May import: ``mavreact.fly`` (the mission check and the sample missions), ``mavreact.analysis`` and
``mavreact.mission`` (batch mode: the vectorised plant, the mission executor, its stages), ``mavreact.flightlog``
(the saturation thresholds), ``mavreact.vehicle`` (the parameter table), ``mavreact.ground`` (the
fault form ``fly --fault`` takes), ``mavreact.instances``, ``mavreact.warm`` (a run's warm start)
and ``mavreact.control`` (the controller names); ``dask.distributed`` and ``rich`` from outside.
And the shared modules (``mavreact.contract``, ``errors``, ``processes``, ``atomic_file``, ``out_dir``).
"""
