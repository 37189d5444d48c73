"""Benchmarks behind ``mavreact bench``; each module has ``add_arguments`` and ``run`` and
prints JSON.

May import: anything it measures: ``mavreact.analysis``, ``mavreact.bus``, ``mavreact.campaign``, ``mavreact.commands``,
``mavreact.control``, ``mavreact.estimation``, ``mavreact.ground``, ``mavreact.mission``,
``mavreact.vehicle``, ``mavreact.launcher``, and all of ``sitl``. Nothing imports ``bench`` but ``commands.bench``.
And the shared modules (``mavreact.contract``, ``errors``, ``processes``, ``atomic_file``,
``out_dir``, ``controller_option``, ``sampled_csv``, ``input_file``, ``log_file``) and ``mavreact.protocol`` (what both ends of a
link share).
"""
