"""mavreact: MAVLink ground station and SITL bridge for a reactive position controller."""
__version__ = "0.1.0"
