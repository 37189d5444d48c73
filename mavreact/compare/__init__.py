"""``mavreact compare``: several controllers on the same plant and reference, side by side
(in process, or ``--loop`` through ``fly``).

May import: ``mavreact.control``, ``mavreact.flightlog``, ``mavreact.fly``, ``mavreact.mission``,
``mavreact.reproduce``, ``mavreact.vehicle``, and ``sitl``'s plant (flown in-process).
And the shared modules (``mavreact.contract``, ``errors``, ``processes``, ``atomic_file``,
``out_dir``, ``mavlink_enums``, ``signing``, ``controller_option``, ``statustext``).
"""
