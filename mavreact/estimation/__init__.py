"""The controller's state estimation: the error-state EKF, its health, its log.

May import: ``mavreact.vehicle`` (the state, sensor and calibration types it estimates from and
into), ``mavreact.control`` (the mixer, to predict the thrust in flight) and ``sitl``'s client API.
And the shared modules (``mavreact.contract``, ``errors``, ``processes``, ``atomic_file``,
``out_dir``, ``mavlink_enums``, ``signing``, ``controller_option``, ``statustext``).
"""
