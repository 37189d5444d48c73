"""One module per sub-command family of the CLI (``mavreact.cli``): argument parsing, and
the call into the package that does the work.

May import: every package (this is the top layer): ``mavreact.analysis``, ``mavreact.bench``, ``mavreact.campaign``,
``mavreact.bus``, ``mavreact.compare``, ``mavreact.control``, ``mavreact.dashboard``,
``mavreact.estimation``, ``mavreact.flightlog``, ``mavreact.fly``, ``mavreact.ground``,
``mavreact.mission``, ``mavreact.reproduce``, ``mavreact.vehicle``, ``mavreact.launcher``; ``sitl`` for ``mavreact sitl``
and ``mavreact rig``.
And the shared modules (``mavreact.contract``, ``errors``, ``processes``, ``atomic_file``,
``out_dir``, ``controller_option``, ``sampled_csv``, ``input_file``, ``log_file``) and ``mavreact.protocol`` (what both ends of a
link share).
"""
