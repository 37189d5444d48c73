"""PX4's navigator and flight tasks: what each mode flies (a ``Plan`` each), the mode registry,
offboard, orbit, follow, the stick modes, return and its destination, and the geofence."""
