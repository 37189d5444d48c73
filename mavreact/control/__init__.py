"""The reactive position controller of the paper, its gains, the mixer and the noise model.

It may use the pure maths of ``sitl`` (``sitl.mathops``, ``sitl.quaternion``,
``sitl.geodesy``), never its plant (model, simulator, server).

The controller knows the vehicle only through what MAVLink carries: position, velocity,
attitude quaternion and body rates, plus its configured mass and rotor geometry (for the
mixer). It never needs the inertia matrix.
"""
