"""What both ends of a MAVLink link share, and nothing else: the enums (results, severities),
PX4's custom-mode encoding, parameter wire values, FTP opcodes, frame splitting, the SI <-> integer
codec, signing and long STATUSTEXT chunks. The autopilot, the ground tools, the dashboard and the
flight log all import it; it imports none of them.

May import: ``sitl``'s units (the integer scalings) and the shared modules (``mavreact.errors``,
``mavreact.atomic_file``, ``mavreact.input_file``).
"""
