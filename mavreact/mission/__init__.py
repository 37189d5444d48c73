"""Missions: the item model and MISSION_ITEM codec, the file formats, the checks, the
command table, geofence and rally, and the trajectory and executor that fly them.

May import: ``mavreact.control`` (the reference's derivatives) and ``sitl``'s client API; never the
vehicle or the ground side, which both build on it.
And the shared modules (``mavreact.contract``, ``errors``, ``processes``, ``atomic_file``,
``out_dir``, ``controller_option``, ``sampled_csv``, ``input_file``, ``log_file``) and ``mavreact.protocol`` (what both ends of a
link share).
"""
