"""Missions: the item model, the file formats, the trajectory and the executor."""
