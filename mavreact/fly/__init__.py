"""``mavreact fly``: from a mission file to a flown, logged and reported mission (the
processes of ``up``, the upload, the flight, the report).

May import: ``mavreact.bus``, ``mavreact.dashboard``, ``mavreact.flightlog``, ``mavreact.ground``,
``mavreact.mission``, ``mavreact.vehicle``, ``mavreact.launcher`` (``up``'s supervisor) and
``sitl``'s client API.
And the shared modules (``mavreact.contract``, ``errors``, ``processes``, ``atomic_file``,
``out_dir``, ``controller_option``, ``sampled_csv``, ``input_file``, ``log_file``) and ``mavreact.protocol`` (what both ends of a
link share).
"""
