"""Flight logs: the MAVLink telemetry log (.tlog) and the post-flight report."""
