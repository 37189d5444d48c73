"""Flight logs: the MAVLink telemetry log (.tlog), the flight directory's files, and the
post-flight report (figures and ``summary.json``).

May import: ``mavreact.control`` (the controllers' bounds), ``mavreact.mission`` (the planned path),
``mavreact.vehicle`` (parameter encoding) and ``sitl``'s client API.
And the shared modules (``mavreact.contract``, ``errors``, ``processes``, ``atomic_file``,
``out_dir``, ``controller_option``, ``sampled_csv``, ``input_file``, ``log_file``) and ``mavreact.protocol`` (what both ends of a
link share).
"""
