"""``MAV_CMD_INJECT_FAILURE`` for the sensors, as PX4 implements it in SITL.

PX4 SITL's simulator interface (``SimulatorMavlink::check_failure_injections``) blocks or
freezes a sensor's simulated messages before the rest of the autopilot sees them; commander
denies the command unless ``SYS_FAILURE_EN`` is 1. Here the controller's sensor layer
(``sensors.SensorReadings``) runs every sim-link HIL_SENSOR / HIL_GPS through ``SensorFaults``:

- units: ``FAILURE_UNIT_SENSOR_GYRO``, ``_ACCEL``, ``_MAG``, ``_BARO``, ``_GPS``;
- types: ``FAILURE_TYPE_OK`` (clear), ``_OFF`` (the sensor's fields are dropped: HIL_SENSOR's
  ``fields_updated`` bits cleared, HIL_GPS not delivered), ``_STUCK`` (the reading frozen at its
  value when the failure began, still stamped with new times); other types are UNSUPPORTED,
  as PX4 answers them;
- ``param3`` is the instance (0: all; this vehicle has one of each sensor).

Motor failures (``FAILURE_UNIT_SYSTEM_MOTOR``: off, stuck, and wrong with param4 the thrust
percentage) are the plant's: the command is checked here as the simulator checks it
(``sitl.motor_faults``) and forwarded to it over the sim link, as PX4's commander hands them to
its simulator; the controller only sees their effects. The simulator's STATUSTEXT (what failed,
and a crash) is passed on to the ground.
"""
from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink

from mavreact.vehicle.commander.state_machine import MavResult

UNIT_NAMES = {mavlink.FAILURE_UNIT_SENSOR_GYRO: "gyro", mavlink.FAILURE_UNIT_SENSOR_ACCEL: "accel",
              mavlink.FAILURE_UNIT_SENSOR_MAG: "mag", mavlink.FAILURE_UNIT_SENSOR_BARO: "baro",
              mavlink.FAILURE_UNIT_SENSOR_GPS: "gps"}
TYPE_NAMES = {mavlink.FAILURE_TYPE_OK: "ok", mavlink.FAILURE_TYPE_OFF: "off", mavlink.FAILURE_TYPE_STUCK: "stuck",
              mavlink.FAILURE_TYPE_GARBAGE: "garbage", mavlink.FAILURE_TYPE_WRONG: "wrong",
              mavlink.FAILURE_TYPE_SLOW: "slow", mavlink.FAILURE_TYPE_DELAYED: "delayed",
              mavlink.FAILURE_TYPE_INTERMITTENT: "intermittent"}
SUPPORTED_TYPES = {"ok", "off", "stuck"}
# HIL_SENSOR fields and fields_updated bits of each IMU unit
_FIELDS = {"accel": (("xacc", "yacc", "zacc"), 0x007), "gyro": (("xgyro", "ygyro", "zgyro"), 0x038),
           "mag": (("xmag", "ymag", "zmag"), 0x1C0),
           "baro": (("abs_pressure", "pressure_alt", "temperature"), 0x200 | 0x800 | 0x1000)}


class SensorFaults:
    """The injected failures of one vehicle: ``state[unit]`` is "off", "stuck" or absent."""

    def __init__(self) -> None:
        self.state: dict[str, str] = {}
        self._stuck: dict[str, tuple] = {}

    def set(self, unit: str, kind: str) -> None:
        if kind == "ok":
            self.state.pop(unit, None)
        else:
            self.state[unit] = kind
        self._stuck.pop(unit, None)

    @property
    def active(self) -> bool:
        return bool(self.state)

    def filter_hil_sensor(self, msg):
        """The HIL_SENSOR the vehicle sees (never None: the other fields still arrive)."""
        changes = {}
        cleared = 0
        for unit, kind in self.state.items():
            spec = _FIELDS.get(unit)
            if spec is None:
                continue
            names, bits = spec
            if kind == "off":
                cleared |= bits
                changes.update({n: 0.0 for n in names})
            elif kind == "stuck":
                frozen = self._stuck.get(unit)
                if frozen is None:
                    frozen = self._stuck[unit] = tuple(getattr(msg, n) for n in names)
                changes.update(zip(names, frozen))
        if not changes:
            return msg
        return msg._replace(fields_updated=msg.fields_updated & ~cleared, **changes)

    def filter_hil_gps(self, msg):
        """The HIL_GPS the vehicle sees, or None (GPS off)."""
        kind = self.state.get("gps")
        if kind == "off":
            return None
        if kind == "stuck":
            frozen = self._stuck.get("gps")
            if frozen is None:
                frozen = self._stuck["gps"] = msg
            return frozen._replace(time_usec=msg.time_usec)
        return msg


MOTOR_TYPES = {mavlink.FAILURE_TYPE_OK: "ok", mavlink.FAILURE_TYPE_OFF: "off", mavlink.FAILURE_TYPE_STUCK: "stuck",
               mavlink.FAILURE_TYPE_WRONG: "thrust"}
N_MOTORS = 4


def inject_motor_failure(ctx, params) -> tuple[MavResult, str]:
    """A motor failure: checked, then forwarded to the simulator over the sim link."""
    kind, instance, pct = MOTOR_TYPES.get(int(params[1] + 0.5)), int(params[2] + 0.5), params[3]
    if kind is None:
        return MavResult.UNSUPPORTED, (f"inject failure: motor type {params[1]:g} is not supported "
                                       "(ok, off, stuck, wrong with param4 = thrust %)")
    if not 0 <= instance <= N_MOTORS:
        return MavResult.DENIED, f"inject failure: no motor {instance} (1..{N_MOTORS}, 0 all)"
    if kind == "thrust" and not (isinstance(pct, (int, float)) and 0.0 < pct < 100.0):
        return MavResult.DENIED, "inject failure: a motor's thrust needs param4 in (0, 100) %"
    if not ctx.send_to_simulator(mavlink.MAV_CMD_INJECT_FAILURE, tuple(params[:4])):
        return MavResult.TEMPORARILY_REJECTED, "inject failure: no sim link to the motors"
    return MavResult.ACCEPTED, ""


def inject_failure(ctx, cmd, link) -> tuple[MavResult, str]:
    """The MAV_CMD_INJECT_FAILURE handler (param1 unit, param2 type, param3 instance)."""
    if ctx.params["SYS_FAILURE_EN"] != 1:
        return MavResult.DENIED, "Failure injection disabled (set SYS_FAILURE_EN to 1)"
    p1, p2, p3 = cmd.params[0], cmd.params[1], cmd.params[2]
    if not all(isinstance(x, (int, float)) and x == x for x in (p1, p2, p3)):
        ctx.reject()
        return MavResult.DENIED, "inject failure: unit, type and instance must be numbers"
    if int(p1 + 0.5) == mavlink.FAILURE_UNIT_SYSTEM_MOTOR:
        return inject_motor_failure(ctx, cmd.params)
    unit, kind, instance = UNIT_NAMES.get(int(p1 + 0.5)), TYPE_NAMES.get(int(p2 + 0.5)), int(p3 + 0.5)
    if unit is None or kind is None or kind not in SUPPORTED_TYPES:
        return MavResult.UNSUPPORTED, (f"inject failure: unit {p1:g} type {p2:g} is not supported "
                                       "(gyro/accel/mag/baro/gps: ok, off, stuck)")
    if instance not in (0, 1):
        return MavResult.UNSUPPORTED, f"inject failure: no {unit} instance {instance} (one of each sensor)"
    faults = ctx.sensors.faults
    if faults is None:
        faults = ctx.sensors.faults = SensorFaults()
    faults.set(unit, kind)
    if not faults.active:
        ctx.sensors.faults = None
    ctx.statustext(f"CMD_INJECT_FAILURE, {unit} {kind}", 4 if kind != "ok" else 6)
    return MavResult.ACCEPTED, ""


COMMANDS = {mavlink.MAV_CMD_INJECT_FAILURE: inject_failure}
