"""In-process analysis tools: the vectorised batch simulator, the Monte Carlo region of
attraction, and their figures.

May import: ``mavreact.control``, ``mavreact.estimation``, ``mavreact.vehicle`` and all of ``sitl`` (the
plant, flown in-process without MAVLink, which the controller process itself never does).
And the shared modules (``mavreact.contract``, ``errors``, ``processes``, ``atomic_file``,
``out_dir``, ``controller_option``, ``sampled_csv``, ``input_file``, ``log_file``) and ``mavreact.protocol`` (what both ends of a
link share).
"""
