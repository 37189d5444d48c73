"""``mavreact compare``: several controllers on the same plant and reference, side by side
(in process, or ``--loop`` through ``fly``), and their steady offsets in a steady wind
(``wind``, ``mavreact analyze wind``).

May import: ``mavreact.control``, ``mavreact.flightlog``, ``mavreact.fly``, ``mavreact.mission``,
``mavreact.reproduce``, ``mavreact.vehicle``, and ``sitl``'s plant (flown in-process).
And the shared modules (``mavreact.contract``, ``errors``, ``processes``, ``atomic_file``,
``out_dir``, ``controller_option``, ``sampled_csv``, ``input_file``, ``log_file``) and ``mavreact.protocol`` (what both ends of a
link share).
"""
