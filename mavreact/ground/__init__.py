"""Ground side: MAVLink connections, the mission, log and FTP protocol clients, and flight
commands (arm, modes, takeoff, ...) sent to a vehicle.

May import: ``mavreact.bus`` (a zenoh link is a connection too), ``mavreact.mission`` (items and their
codec), ``mavreact.vehicle`` (the mode encoding and FTP opcodes both ends share) and
``sitl``'s client API.
And the shared modules (``mavreact.contract``, ``errors``, ``processes``, ``atomic_file``,
``out_dir``, ``controller_option``, ``sampled_csv``, ``input_file``, ``log_file``) and ``mavreact.protocol`` (what both ends of a
link share).
"""
