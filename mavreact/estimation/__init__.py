"""The controller's state estimation: the state it flies on and its local frame (``state``, with the
truth-fed estimator), the error-state EKF, its health, its log.

May import: ``mavreact.control`` (the mixer, to predict the thrust in flight) and ``sitl``'s client API.
And the shared modules (``mavreact.contract``, ``errors``, ``processes``, ``atomic_file``,
``out_dir``, ``controller_option``, ``sampled_csv``, ``input_file``, ``log_file``) and ``mavreact.protocol`` (what both ends of a
link share).
"""
