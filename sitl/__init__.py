"""sitl: the quadrotor simulator (plant, sensors, sim clock, PX4 simulator MAVLink API).

It imports nothing from ``mavreact``. Frames: NED inertial, FRD body, scalar-first
quaternions mapping body to inertial, SI units.
"""
