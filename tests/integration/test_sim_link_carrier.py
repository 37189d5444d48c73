"""A fleet's simulator process (``sitl --and``): vehicles stepped as one block fly bit for bit
as each alone, and one sim link connection may carry several vehicles' frames (routed by the
MAVLink header's sysid), falling back to each vehicle's own connection when it closes."""
from __future__ import annotations

import os
import select
import signal
import socket
import time

import pytest
from conftest import allocate_instance
from pymavlink.dialects.v20 import common as mavlink
from test_sitl_process import wait_for_line

from sitl.wire import Encoder, encode_command_long

pytestmark = pytest.mark.integration

MAV_CMD_DO_SET_SERVO = 183  # not one the simulator takes: answered UNSUPPORTED


class Raw:
    """A raw TCP client of one vehicle's port that sends frames under any sysid and reads
    whatever arrives, every message with the sysid of its frame."""

    def __init__(self, instance: int) -> None:
        self.sock = socket.create_connection(("127.0.0.1", 4560 + instance), timeout=5.0)
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.rx = mavlink.MAVLink(None)
        self.rx.robust_parsing = True

    def read_once(self, timeout_s: float = 5.0) -> list:
        """One ``recv`` (after the first bytes are there and a moment more): [(sysid, message)]."""
        assert select.select([self.sock], [], [], timeout_s)[0], "nothing arrived"
        time.sleep(0.1)  # a second sendall would land meanwhile and show as a second state
        data = self.sock.recv(1 << 20)
        if not data:
            raise ConnectionError("sitl closed the connection")
        return [(m.get_srcSystem(), m) for m in self.rx.parse_buffer(data) or [] if m.get_type() != "BAD_DATA"]

    def states(self, timeout_s: float = 5.0) -> dict:
        """sysid -> time_usec of the HIL_STATE_QUATERNION frames of one read."""
        out: dict = {}
        for sysid, m in self.read_once(timeout_s):
            if m.get_type() == "HIL_STATE_QUATERNION":
                assert sysid not in out, f"two states of sysid {sysid} in one read"
                out[sysid] = m.time_usec
        return out

    def quiet(self, wait_s: float = 0.3) -> bool:
        return not select.select([self.sock], [], [], wait_s)[0]

    def close(self) -> None:
        self.sock.close()


def controls(sysid: int, time_usec: int, u: float = 0.7) -> bytes:
    return Encoder(sysid, 1).hil_actuator_controls(time_usec, u, u, u, u, 128, 1)


def test_that_one_connection_carries_two_vehicles_and_closing_it_falls_back_to_their_own(processes):
    i = allocate_instance(2)
    sa, sb = 1 + i, 2 + i  # the contract's sysids (i < 250: no wrap)
    proc = processes.mavreact("sitl", "--instance", str(i), "--speed", "max", "--and", "--instance", str(i + 1),
                              "--speed", "max")
    wait_for_line(processes, proc, f"sitl instance {i + 1} listening on tcp")
    a, b = Raw(i), Raw(i + 1)
    assert a.states() == {sa: 0} and b.states() == {sb: 0}  # each on its own connection first
    # controls for both on a's connection, with a command for b: both advance, both states and
    # b's COMMAND_ACK come back on a's connection in one write
    a.sock.sendall(controls(sa, 0) + encode_command_long(Encoder(sb, 1), MAV_CMD_DO_SET_SERVO, (0.0,) * 7)
                   + controls(sb, 0))
    got = a.read_once()
    states = {s: m.time_usec for s, m in got if m.get_type() == "HIL_STATE_QUATERNION"}
    acks = [(s, m.command, m.result) for s, m in got if m.get_type() == "COMMAND_ACK"]
    assert states == {sa: 4000, sb: 4000}
    assert acks == [(sb, MAV_CMD_DO_SET_SERVO, mavlink.MAV_RESULT_UNSUPPORTED)]
    assert b.quiet()  # nothing for b on its own connection while a's carries it
    for t in range(4000, 40000, 4000):  # lockstep of both over one connection
        a.sock.sendall(controls(sa, t) + controls(sb, t))
        assert a.states() == {sa: t + 4000, sb: t + 4000}
    a.close()  # a's controller is lost; b goes back to its own connection, its state sent there again
    wait_for_line(processes, proc, f"sitl {i}: controller lost at t=0.040s (disconnected)")
    assert b.states() == {sb: 40000}
    b.sock.sendall(controls(sb, 40000))
    assert b.states() == {sb: 44000}
    # a sysid this process does not serve stays with the vehicle whose port it came in on
    b.sock.sendall(controls(250, 44000))
    assert b.states() == {sb: 48000}
    # controls for a (no controller connected) on b's connection are dropped: a stays frozen
    b.sock.sendall(controls(sa, 40000))
    assert b.quiet()
    a2 = Raw(i)
    assert a2.states() == {sa: 40000}
    a2.close()
    b.close()


def _fleet_argv(first: int, tmp_path, tag: str, vehicles, speed: str) -> tuple:
    """Vehicle k of ``vehicles`` is instance first + k, with its own seed, spawn point and set-point."""
    sim, ctl = ["sitl", "--block-min", "2", "--jit", "off"], ["controller"]  # the numpy block (``sitl.block``)
    for n, k in enumerate(vehicles):
        j = first + k
        sim += (["--and"] if n else []) + [
            "--instance", str(j), "--speed", speed, "--sensors", "realistic", "--seed", str(7 + k),
            "--initial-position", f"0,{3 * k},0", "--truth-csv", str(tmp_path / f"{tag}{k}.csv")]
        ctl += (["--and"] if n else []) + [
            "--instance", str(j), "--api", "none", "--estimator", "ekf", "--fly-setpoint", f"{1 + k},{3 * k - 1},-3",
            "--exit-after", str(EXIT_AFTER_S)]
    return sim, ctl


EXIT_AFTER_S = 15.0  # the EKF aligns and the vehicles take off at about 10 s


def _fly(processes, *pairs: tuple) -> list[str]:
    """Each (sim argv, controller argv, last instance) a process pair of its own, all at once
    (lockstep pairs: each flies its own sim time whatever the others do); the simulators' logs."""
    sims = []
    for sim_argv, _, last_instance in pairs:
        sims.append(processes.mavreact(*sim_argv))
        wait_for_line(processes, sims[-1], f"sitl instance {last_instance} listening on tcp")
    ctls = [processes.mavreact(*ctl_argv) for _, ctl_argv, _ in pairs]
    for ctl in ctls:
        assert ctl.wait(timeout=120) == 0
    for sim in sims:
        os.killpg(sim.pid, signal.SIGTERM)
        assert sim.wait(timeout=20) == 0
    return [processes.log(sim) for sim in sims]


def _rows_up_to(path, t_s: float) -> list:
    lines = path.read_text().splitlines()
    return [r for r in lines[1:] if float(r.split(",", 1)[0]) <= t_s]


def test_that_three_vehicles_flown_grouped_log_the_same_truth_as_each_flown_alone(processes, tmp_path):
    """Grouped: one sim process (at --speed 1, so the three vehicles' steps fall due together and
    run as one block) and one controller process; alone: a process pair each, at --speed max."""
    i = allocate_instance(3)
    sim, ctl = _fleet_argv(i, tmp_path, "grouped", range(3), "1")
    out, = _fly(processes, (sim, ctl, i + 2))
    summary = next(line for line in out.splitlines() if " vehicle steps, " in line).split()
    steps, in_blocks = int(summary[1]), int(summary[4])
    assert steps >= 3 * EXIT_AFTER_S * 250 and in_blocks > steps / 2  # most steps flew in the block (all when idle)
    # the same vehicles one by one, each in a process pair of its own (the three pairs at once)
    _fly(processes, *((*_fleet_argv(i, tmp_path, "alone", [k], "max"), i + k) for k in range(3)))
    for k in range(3):
        grouped = _rows_up_to(tmp_path / f"grouped{k}.csv", EXIT_AFTER_S - 0.5)
        alone = _rows_up_to(tmp_path / f"alone{k}.csv", EXIT_AFTER_S - 0.5)
        assert len(grouped) == len(alone) == 1 + round((EXIT_AFTER_S - 0.5) * 100)
        assert grouped == alone, f"vehicle {k}: first difference at row {next(j for j, (g, a) in enumerate(zip(grouped, alone)) if g != a)}"
        assert float(alone[-1].split(",")[3]) < -1.0  # it flew (D up past a metre)
