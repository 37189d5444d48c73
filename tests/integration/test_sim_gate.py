"""The simulator's sim-time gate with a real simulator and controller (``sitl.gate``): it holds
at the sim time asked, answers when held, lets go to the next hold and for good; a held
simulator is not taken for lost (its heartbeat on the sim link: the vehicle stays healthy and
arms), while a killed one still is."""
from __future__ import annotations

import signal
import time

import pytest
from pymavlink import mavutil
from vehicle_helpers import Client, start_pair

from sitl.rig import send

pytestmark = pytest.mark.integration
MAV_STATE_CRITICAL = mavutil.mavlink.MAV_STATE_CRITICAL


def ask(instance: int, text: str, timeout_s: float = 10.0) -> str:
    return send("127.0.0.1", 4560 + instance, text, timeout_s)


def until_held(instance: int, timeout_s: float = 30.0) -> str:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            reply = ask(instance, "gate status", 0.5)
        except OSError:  # not listening yet
            time.sleep(0.1)
            continue
        if reply.startswith("held"):
            return reply
        time.sleep(0.05)
    raise AssertionError("the simulator never held")


def sim_times_over(c: Client, wall_s: float) -> tuple[list[float], list[int]]:
    """The sim times of the vehicle's ATTITUDE and its heartbeats' system_status over ``wall_s``."""
    times, status = [], []
    end = time.monotonic() + wall_s
    while time.monotonic() < end:
        m = c.pump(0.05)
        if m is None:
            continue
        if m.get_type() == "ATTITUDE":
            times.append(m.time_boot_ms / 1e3)
        elif m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1:
            status.append(m.system_status)
    return times, status


def test_that_a_held_simulator_holds_answers_lets_go_and_is_not_taken_for_lost(processes, instance):
    sim, ctl = start_pair(processes, instance, sitl_args=("--hold-at", "1.5"))
    assert until_held(instance) == "held t=1.500000"
    c = Client(instance)
    c.connect()
    times, status = sim_times_over(c, 1.5)  # three times the controller's sim-link-lost delay
    assert times and max(times) <= 1.5 and min(times[len(times) // 2:]) == max(times), times  # frozen
    assert status and MAV_STATE_CRITICAL not in status, status  # not lost: standby
    assert c.command(mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mavutil.mavlink.MAV_RESULT_ACCEPTED
    assert c.command(mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0) == mavutil.mavlink.MAV_RESULT_ACCEPTED
    assert ask(instance, "gate run 3") == "held t=3.000000"  # the answer comes at the hold
    assert ask(instance, "gate status") == "held t=3.000000"
    assert ask(instance, "gate go") == "ok free"
    times, _ = sim_times_over(c, 1.0)
    assert times and max(times) > 4.0, times  # free: at --speed max far beyond in a second
    assert ask(instance, "gate hold 1").startswith("held t=")  # already passed: held at once, where it is
    assert ask(instance, "gate run 2").startswith("held t=")  # and a time already passed holds there
    assert ask(instance, "gate jump").startswith("error: unknown command")
    assert ask(instance, "status") == "ok free"  # the calibration fixture's commands answer as before

    sim.send_signal(signal.SIGKILL)  # a killed simulator: lost within the delay, as ever
    sim.wait(timeout=10)
    _, status = sim_times_over(c, 1.5)
    assert status and status[-1] == MAV_STATE_CRITICAL, status
    assert c.command(mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == \
        mavutil.mavlink.MAV_RESULT_TEMPORARILY_REJECTED
    c.close()


def test_that_the_gate_answers_before_any_controller_connects(processes, instance):
    """A ground tool may set the gate up before the controller starts: the simulator answers
    while it waits for its first connection, and the hold set then is where it holds."""
    processes.mavreact("sitl", "--instance", str(instance), "--speed", "max", "--hold-at", "2")
    deadline = time.monotonic() + 30.0
    reply = None
    while reply is None and time.monotonic() < deadline:
        try:
            reply = ask(instance, "gate status", 0.5)
        except OSError:  # not listening yet (the old simulator never answered here at all)
            time.sleep(0.1)
    assert reply == "running to 2.000000"
    assert ask(instance, "status") == "ok free"  # the fixture's own commands too
    assert ask(instance, "gate go") == "ok free"
    assert ask(instance, "gate status") == "free"
    with pytest.raises(OSError):  # a hold's answer comes when held: not before a controller connects
        ask(instance, "gate hold 1.5", 0.5)
    assert ask(instance, "gate status") == "running to 1.500000"
    processes.mavreact("controller", "--instance", str(instance), "--gcs", f"127.0.0.1:{18570 + instance}",
                       "--api", "none")
    assert until_held(instance) == "held t=1.500000"


def test_that_a_fleet_simulator_refuses_a_hold_in_one_line(processes, instance):
    proc = processes.mavreact("sitl", "--instance", str(instance), "--hold-at", "1", "--and", "--instance",
                              str(instance + 1))
    assert proc.wait(timeout=30) == 2
    log = processes.log(proc)
    assert "--hold-at: a simulator of several vehicles (--and) has no sim-time gate" in log and "Traceback" not in log


def test_that_pacing_starts_afresh_after_a_hold_at_a_real_time_speed(processes, instance):
    """At --speed 2 a hold of 1.5 s of wall time is not caught up by a burst after it: the
    sim clock goes on at twice the wall clock at most."""
    sim, ctl = start_pair(processes, instance, sitl_args=("--hold-at", "0.5", "--speed", "2"))
    assert until_held(instance) == "held t=0.500000"
    c = Client(instance)
    c.connect()
    time.sleep(1.5)
    c.drain()
    assert ask(instance, "gate go") == "ok free"
    t0 = time.monotonic()
    times, _ = sim_times_over(c, 1.0)
    wall_s = time.monotonic() - t0
    assert times and 0.5 < max(times) <= 0.5 + 2.0 * wall_s + 0.2, (times[:3], times[-3:], wall_s)
    c.close()
