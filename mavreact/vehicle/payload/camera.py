"""The simulated camera's trigger logic, on sim time: when pictures are taken. Pure: no IO.

What triggers a picture, as PX4's ``camera_trigger`` and the MAVLink camera protocol define it:

- **single shot**: ``IMAGE_START_CAPTURE`` with one image, ``DO_DIGICAM_CONTROL`` param5 = 1,
  ``DO_SET_CAM_TRIGG_DIST`` param3 > 0 ("trigger once now");
- **interval**: ``IMAGE_START_CAPTURE`` (interval s, count; 0 = until stopped), or
  ``DO_SET_CAM_TRIGG_INTERVAL`` (cycle ms). The first picture is taken at once, then one per
  interval of sim time, until ``IMAGE_STOP_CAPTURE`` or the count is reached;
- **distance**: ``DO_SET_CAM_TRIGG_DIST`` (m > 0 starts, 0 pauses, -1 stops). As PX4's
  ``update_distance``: a picture when triggering starts, then one each time the vehicle is
  ``distance`` metres (horizontally, in the local frame) from where the last one was taken.
  Unlike PX4, a picture taken for any reason (a "trigger once now" among them) restarts the
  count: QGroundControl's surveys trigger once at the start of every transect, and that
  transect's pictures are then spaced from its first.

A camera takes at most one picture per control step: triggers that fall on the same step
(the start of distance triggering and a "trigger once now" of the same command) are one
picture. ``step(t_s, pos_ned_m)`` runs once per control step and returns how many pictures
are due now (0 or 1); the caller takes it with the state of that step as the geotag.
"""
from __future__ import annotations

import math

CAMERA_MODE_IMAGE, CAMERA_MODE_VIDEO, CAMERA_MODE_IMAGE_SURVEY = 0, 1, 2
MIN_INTERVAL_S = 0.1  # the fastest the simulated camera shoots (10 pictures/s)
MAX_INTERVAL_S = 3600.0
MAX_DISTANCE_M = 10_000.0


class Camera:
    """Trigger state: see the module docstring. Angles, positions SI, NED; times sim seconds."""

    def __init__(self) -> None:
        self.mode = CAMERA_MODE_IMAGE
        self.image_count = 0  # pictures taken so far; the next one's index
        self.interval_s: float | None = None  # interval capture running
        self.remaining: int | None = None  # pictures left of an interval capture (None: until stopped)
        self._next_shot_s: float | None = None
        self.distance_m: float | None = None  # distance triggering set (and not stopped)
        self.distance_paused = False
        self._last_shot_ne: tuple[float, float] | None = None
        self._pending = 0  # single shots requested, taken at the next step
        self.last_sequence: float | None = None  # IMAGE_START_CAPTURE param4 of the last single shot
        self.video_since_s: float | None = None  # sim time recording started, or None

    # ------------------------------------------------------------------ commands
    def shoot_once(self) -> None:
        self._pending += 1

    def start_interval(self, interval_s: float, count: int | None, now_s: float) -> None:
        """Pictures every ``interval_s`` from now (the first at once); ``count`` of them, or
        until stopped when None."""
        self.interval_s = float(interval_s)
        self.remaining = count
        self._next_shot_s = now_s

    def stop_interval(self) -> None:
        self.interval_s = None
        self.remaining = None
        self._next_shot_s = None

    def set_trigger_distance(self, distance_m: float) -> None:
        """PX4's DO_SET_CAM_TRIGG_DIST param1: > 0 start (or change), 0 pause, -1 stop."""
        if distance_m > 0:
            restart = self.distance_m is None or self.distance_paused
            self.distance_m = float(distance_m)
            self.distance_paused = False
            if restart:
                self._last_shot_ne = None  # the counter restarts (and shoots) at the next step
        elif distance_m == 0:
            if self.distance_m is not None:
                self.distance_paused = True
                self._last_shot_ne = None
        else:
            self.distance_m = None
            self.distance_paused = False
            self._last_shot_ne = None

    def stop_all(self) -> None:
        """IMAGE_STOP_CAPTURE: every kind of triggering stops."""
        self.stop_interval()
        self.set_trigger_distance(-1)
        self._pending = 0

    def start_video(self, now_s: float) -> bool:
        """True when recording starts now (False: it already was)."""
        if self.video_since_s is not None:
            return False
        self.video_since_s = now_s
        return True

    def stop_video(self) -> float | None:
        """The length recorded (s), or None when not recording."""
        if self.video_since_s is None:
            return None
        since, self.video_since_s = self.video_since_s, None
        return since

    # ------------------------------------------------------------------ state
    @property
    def active(self) -> bool:
        """Is anything waiting to trigger (a step can then take a picture)?"""
        return self._pending > 0 or self.interval_s is not None or (
            self.distance_m is not None and not self.distance_paused)

    @property
    def capturing_interval(self) -> bool:
        return self.interval_s is not None or (self.distance_m is not None and not self.distance_paused)

    def recording_time_s(self, now_s: float) -> float:
        return 0.0 if self.video_since_s is None else max(0.0, now_s - self.video_since_s)

    # ------------------------------------------------------------------ the control step
    def step(self, t_s: float, pos_ned_m) -> int:
        """How many pictures to take now, 0 or 1 (one advances ``image_count``)."""
        shots = self._pending
        self._pending = 0
        if self.interval_s is not None and self._next_shot_s is not None and t_s >= self._next_shot_s:
            shots += 1
            # keep the schedule (no burst after a pause of the calls)
            self._next_shot_s = max(self._next_shot_s + self.interval_s, t_s)
            if self.remaining is not None:
                self.remaining -= 1
                if self.remaining <= 0:
                    self.stop_interval()
        if self.distance_m is not None and not self.distance_paused:
            ne = (pos_ned_m[0], pos_ned_m[1])
            last = self._last_shot_ne
            if last is None:
                self._last_shot_ne = ne
                shots += 1
            elif math.hypot(ne[0] - last[0], ne[1] - last[1]) >= self.distance_m:
                shots += 1
            if shots:
                self._last_shot_ne = ne  # any picture restarts the distance count
        shots = min(shots, 1)
        self.image_count += shots
        return shots
