"""Benchmarks behind ``mavreact bench``; each module has ``add_arguments`` and ``run``."""
