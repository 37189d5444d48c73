"""sitl: the quadrotor simulator (plant, sensors, sim clock, PX4's simulator MAVLink API).

Owns: the rigid-body and rotor model (``model``, ``integrator``, ``fastpath``), the airframes
(``airframe``, ``airframes/``), the sensor models, the lockstep server and fleet server, the
calibration rig, the truth log, and the simulator's CLI (``python -m sitl``).

May import: the standard library, numpy, pymavlink; nothing from ``mavreact`` (a unit test
checks it), so the simulator ships and runs on its own.

Client API. Like a simulator that ships its SDK, ``sitl`` publishes the few modules a
controller or a ground tool needs to talk to it, listed in :data:`CLIENT_API`: where to find
an instance and its sysid (``contract``), MAVLink's integer scalings (``units``), the sim
link's frames (``wire``) and its lockstep wait (``busypoll``), and the conventions of its
frames (``geodesy``: geodetic <-> NED about a home; ``quaternion``: scalar-first body ->
NED; ``mathops``: the float/array operation namespaces the maths is written against). They
import only each other, the standard library and numpy. Everything else is the plant: the
controller process and the ground side never import it (``tests/unit/sitl/test_layering.py``);
in-process tools that fly the model without MAVLink (``reproduce``, ``compare``,
``analysis``, ``bench``) do.

Frames: NED inertial, FRD body, scalar-first quaternions mapping body to inertial, SI units.
"""

CLIENT_API = ("sitl.contract", "sitl.units", "sitl.wire", "sitl.busypoll", "sitl.geodesy", "sitl.quaternion",
              "sitl.mathops")
