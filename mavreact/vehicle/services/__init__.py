"""The vehicle's services: parameters, persistent storage, log download, FTP, sensor
calibration, the battery, and the plug-in service framework."""
