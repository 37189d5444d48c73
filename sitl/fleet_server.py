"""Several vehicles in one simulator process, as Gazebo serves several PX4 instances.

Each vehicle keeps everything the single-vehicle server (``sitl.server``) gives it: its own
TCP listener on 127.0.0.1:4560+I, its own lockstep exchange, pacing, lost-controller rule and
truth log. One ``select`` loop serves them all, and their real-time schedules share one
phase: at ``--speed 1`` the states of all vehicles go out in the same wake-up, every
controller answers, and the process sleeps again. On a small machine that is what lets a
fleet fly in real time: the wake-ups per exchange period stop growing with the fleet
(``mavreact bench bus`` measures it).

A vehicle whose controller is lost waits, frozen, for the next connection on its own port;
the others fly on. SIGTERM/SIGINT close every socket, finish every truth CSV and return 0.
"""
from __future__ import annotations

import math
import select
import signal
import socket
import sys
import time

from .busypoll import settle_gc
from .exchange import Exchange, SitlConfig
from .pacing import Pacer
from .server import RECV_BYTES, Shutdown, SitlError, on_shutdown_signal, open_listener, start_line
from .truth_log import TruthLog, truth_status
from .wire import Controls, ControlsReader

IDLE_WAIT_S = 0.5  # the longest select() when nothing is due


class Slot:
    """One vehicle of the group: its listener, its controller connection and where it is in
    the exchange (``due_s``: wall time to send the pending state; ``deadline_s``: when the
    controller counts as lost if no answer has come)."""

    def __init__(self, config: SitlConfig, truth: TruthLog | None) -> None:
        self.config = config
        self.truth = truth
        self.exchange = Exchange(config, truth)
        self.pacer = Pacer(config.speed)
        self.listener: socket.socket | None = None
        self.conn: socket.socket | None = None
        self.reader = ControlsReader()
        self.due_s: float | None = None
        self.deadline_s = math.inf

    @property
    def period_wall_s(self) -> float:
        speed = self.pacer.speed
        return 0.0 if speed is None else self.exchange.period_us / 1e6 / speed

    def sim_s(self) -> float:
        return self.exchange.exchanges * self.exchange.period_us / 1e6


class FleetServer:
    """The select loop over every vehicle's listener and connection (no signal handling)."""

    def __init__(self, slots: list[Slot], clock=time.monotonic) -> None:
        self.slots = slots
        self.clock = clock
        self.phase0_s = clock()  # the common phase of every vehicle's real-time schedule

    def _aligned(self, now: float, period_s: float) -> float:
        """The first instant of the common schedule at or after ``now``."""
        if period_s <= 0.0:
            return now
        return self.phase0_s + math.ceil((now - self.phase0_s) / period_s - 1e-9) * period_s

    def _connect(self, slot: Slot) -> None:
        conn, addr = slot.listener.accept()
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        conn.settimeout(None)  # blocking: recv only after select() saw it readable, sendall whole
        slot.conn = conn
        slot.reader = ControlsReader()
        ex = slot.exchange
        print(f"sitl {slot.config.instance}: controller connected from {addr[0]}:{addr[1]} "
              f"at t={ex.time_usec / 1e6:.3f}s", flush=True)
        now = self.clock()
        slot.pacer.anchor(slot.sim_s(), self._aligned(now, slot.period_wall_s))
        slot.due_s = now  # the current state, at once: the new controller takes over from here

    def _lose(self, slot: Slot, reason: str) -> None:
        if slot.conn is not None:
            slot.conn.close()
        slot.conn = None
        slot.due_s = None
        slot.deadline_s = math.inf
        print(f"sitl {slot.config.instance}: controller lost at t={slot.exchange.time_usec / 1e6:.3f}s ({reason})",
              flush=True)

    def _read(self, slot: Slot) -> None:
        try:
            data = slot.conn.recv(RECV_BYTES)
        except (BlockingIOError, InterruptedError):
            return
        except OSError as exc:
            self._lose(slot, "disconnected" if isinstance(exc, ConnectionResetError)
                       else f"connection error: {exc.strerror or exc}")
            return
        if not data:
            self._lose(slot, "disconnected")
            return
        answered = False
        for m in slot.reader.feed(data):
            if m.__class__ is not Controls:  # a COMMAND_LONG: a motor failure to inject
                slot.exchange.command(m)
            elif slot.due_s is None and slot.exchange.answer(m):
                answered = True
        if slot.exchange.notices:
            for line in slot.exchange.notices:
                print(line, flush=True)
            slot.exchange.notices.clear()
        if answered:
            now = self.clock()
            slot.due_s = now + slot.pacer.delay_s(slot.sim_s(), now)
            slot.deadline_s = math.inf

    def _send(self, slot: Slot, now: float) -> None:
        slot.due_s = None
        try:
            slot.conn.sendall(slot.exchange.frames)
        except OSError as exc:
            self._lose(slot, "disconnected" if isinstance(exc, (ConnectionResetError, BrokenPipeError))
                       else f"connection error: {exc.strerror or exc}")
            return
        slot.exchange.prepare()  # the next exchange's noise, while the controller works
        slot.deadline_s = now + slot.config.lost_timeout_s

    def run_once(self) -> None:
        now = self.clock()
        wake = now + IDLE_WAIT_S
        rlist = []
        for slot in self.slots:
            if slot.conn is None:
                rlist.append(slot.listener)
                continue
            rlist.append(slot.conn)
            wake = min(wake, slot.due_s if slot.due_s is not None else slot.deadline_s)
        readable = select.select(rlist, [], [], max(0.0, wake - now))[0]
        for slot in self.slots:
            if slot.conn is None:
                if slot.listener in readable:
                    self._connect(slot)
            elif slot.conn in readable:
                self._read(slot)
        now = self.clock()
        for slot in self.slots:
            if slot.conn is None:
                continue
            if slot.due_s is not None:
                if slot.due_s <= now:
                    self._send(slot, now)
            elif now >= slot.deadline_s:
                self._lose(slot, f"no controls for {slot.config.lost_timeout_s:g} s")

    def close(self) -> None:
        for slot in self.slots:
            for sock in (slot.conn, slot.listener):
                if sock is not None:
                    sock.close()
            slot.conn = slot.listener = None


def serve_many(configs: list[SitlConfig]) -> int:
    """Run the vehicles of ``configs`` in this process until SIGTERM/SIGINT; returns 0."""
    ports = [c.port for c in configs]
    if len(set(ports)) != len(ports):
        raise SitlError("two vehicles of one simulator process have the same --instance")
    slots: list[Slot] = []
    old_term = signal.signal(signal.SIGTERM, on_shutdown_signal)
    old_int = signal.signal(signal.SIGINT, on_shutdown_signal)
    server = FleetServer(slots)
    listeners = []
    try:
        for config in configs:  # every port first: a taken one stops us before any file is made
            listeners.append(open_listener(config.host, config.port))
        for config, listener in zip(configs, listeners):
            truth = None
            if config.truth_csv is not None:
                try:
                    truth = TruthLog(config.truth_csv)
                except OSError as exc:
                    raise SitlError(f"--truth-csv: cannot write {config.truth_csv}.part ({exc.strerror})") from None
            slots.append(Slot(config, truth))
            slots[-1].listener = listener
        settle_gc()
        for slot in slots:
            print(start_line(slot.config), flush=True)
        server.phase0_s = server.clock()
        while True:
            server.run_once()
    except Shutdown:
        pass
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        server.close()
        for listener in listeners:
            listener.close()
        for slot in slots:
            if slot.truth is not None:
                slot.truth.close()
        signal.signal(signal.SIGTERM, old_term)
        signal.signal(signal.SIGINT, old_int)
    sys.stdout.flush()
    return truth_status([slot.truth for slot in slots])
