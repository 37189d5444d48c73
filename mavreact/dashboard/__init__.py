"""The live terminal dashboard: telemetry snapshots, pure views, and the live loop."""
from .snapshot import LinkSnapshot, SigningState, TelemetrySnapshot, VehicleSnapshot
from .tracker import TelemetryTracker

__all__ = ["LinkSnapshot", "SigningState", "TelemetrySnapshot", "TelemetryTracker", "VehicleSnapshot"]
