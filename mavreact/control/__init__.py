"""The reactive position controller of the paper, its gains, the mixer and the noise model.

The controller knows the vehicle only through what MAVLink carries: position, velocity,
attitude quaternion and body rates, plus its configured mass and rotor geometry (for the
mixer). It never needs the inertia matrix.

May import: nothing else of ``mavreact``; ``sitl``'s client API (``sitl.mathops``,
``sitl.quaternion``, ``sitl.geodesy``), never its plant.
And the shared modules (``mavreact.contract``, ``errors``, ``processes``, ``atomic_file``,
``out_dir``, ``controller_option``, ``sampled_csv``, ``input_file``, ``log_file``) and ``mavreact.protocol`` (what both ends of a
link share).
"""
