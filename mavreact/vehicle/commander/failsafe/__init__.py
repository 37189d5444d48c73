"""The failsafes: data-link loss and position (estimator) loss. The low-battery failsafe lives
with the battery (``vehicle.services.battery``)."""
