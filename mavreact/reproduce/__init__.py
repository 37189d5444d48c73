"""The paper's two simulation cases reproduced in one process (``mavreact reproduce``).

``cases`` defines case 1 and case 2, ``run`` flies them in a closed loop with the reactive
law, ``output`` writes the CSV and JSON, ``figures`` the PNG figures.

May import: ``mavreact.control`` and ``sitl``'s plant (flown in-process, without MAVLink).
And the shared modules (``mavreact.contract``, ``errors``, ``processes``, ``atomic_file``,
``out_dir``, ``controller_option``, ``sampled_csv``, ``input_file``, ``log_file``) and ``mavreact.protocol`` (what both ends of a
link share).
"""
