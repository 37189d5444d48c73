"""The vehicle's payload: a simulated camera, a gimbal, the region of interest and the
auxiliary outputs (servos, relays, gripper, winch, parachute). ``service.Payload`` is the
state; ``commands.COMMANDS`` the MAV_CMDs that act on it."""
