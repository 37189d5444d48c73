"""The live terminal dashboard: telemetry snapshots, pure views, and the live loop.

May import: ``mavreact.control`` (the bounds it shows), ``mavreact.flightlog`` (it writes the tlog of
what it sees), ``mavreact.vehicle`` (the mode names) and ``sitl``'s client API.
And the shared modules (``mavreact.contract``, ``errors``, ``processes``, ``atomic_file``,
``out_dir``, ``controller_option``, ``sampled_csv``, ``input_file``, ``log_file``) and ``mavreact.protocol`` (what both ends of a
link share).
"""
from .snapshot import LinkSnapshot, SigningState, TelemetrySnapshot, VehicleSnapshot
from .tracker import TelemetryTracker

__all__ = ["LinkSnapshot", "SigningState", "TelemetrySnapshot", "TelemetryTracker", "VehicleSnapshot"]
