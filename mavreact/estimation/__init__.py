"""The controller's state estimation: the error-state EKF, its health, its log."""
