"""The controller process: a PX4-style companion autopilot that knows the vehicle only
through MAVLink (the sim link) and speaks MAVLink to ground stations (the GCS links).

May import: ``mavreact.control``, ``mavreact.estimation``, ``mavreact.mission`` and ``sitl``'s client
API; never the ground side, the bus (it is handed a link) or the plant.
And the shared modules (``mavreact.contract``, ``errors``, ``processes``, ``atomic_file``,
``out_dir``, ``controller_option``, ``sampled_csv``, ``input_file``, ``log_file``) and ``mavreact.protocol`` (what both ends of a
link share).
"""
