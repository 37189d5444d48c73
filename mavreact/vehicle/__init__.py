"""The controller process: a PX4-style companion autopilot that knows the vehicle only
through MAVLink (the sim link) and speaks MAVLink to ground stations (the GCS links)."""
