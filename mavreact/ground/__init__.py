"""Ground side: connections, the mission protocol client and flight commands over MAVLink."""
