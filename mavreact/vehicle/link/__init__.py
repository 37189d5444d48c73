"""The vehicle's ground links (PX4's ``mavlink`` module): transports and peer sockets, bad-input
counters, the message handlers, command decoding and dispatch, the telemetry streams, and the
mission transfer protocol."""
