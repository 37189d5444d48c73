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
import time

from .block import BlockStepper
from .busypoll import settle_gc
from .compiled import kernel_for
from .exchange import Exchange, SitlConfig
from .pacing import Pacer, leave_realtime
from .server import RECV_BYTES, Shutdown, SitlError, on_shutdown_signal, open_listener, print_notices, start_line
from .truth_log import TruthLog, truth_status
from .wire import Controls, ControlsReader

IDLE_WAIT_S = 0.5  # the longest select() when nothing is due
BLOCK_MIN = SitlConfig.block_min  # vehicles due together from which their physics is one numpy step (``sitl.block``)


class Link:
    """One controller connection: the vehicle whose port accepted it (``owner``) and its reader.
    ``out``: the frames going out on it in this wake-up (one ``sendall``)."""

    def __init__(self, sock: socket.socket, owner: Slot) -> None:
        self.sock = sock
        self.owner = owner
        self.reader = ControlsReader()
        self.out: list = []


class Slot:
    """One vehicle of the group: its listener, its own controller connection (``conn``), the
    connection its frames go out on (``carrier``: its own, or the one its latest frames came
    in on), and where it is in the exchange (``pending``: controls that answered the current
    state, the step waiting for its wall time; ``due_s``: wall time to send the next state;
    ``deadline_s``: when the controller counts as lost if no answer has come)."""

    def __init__(self, config: SitlConfig, truth: TruthLog | None) -> None:
        self.config = config
        self.truth = truth
        self.exchange = Exchange(config, truth)
        self.pacer = Pacer(config.speed)
        self.listener: socket.socket | None = None
        self.conn: Link | None = None
        self.carrier: Link | None = None
        self.pending: Controls | None = None
        self.due_s: float | None = None
        self.deadline_s = math.inf

    @property
    def period_wall_s(self) -> float:
        speed = self.pacer.speed
        return 0.0 if speed is None else self.exchange.period_us / 1e6 / speed

    def sim_s(self) -> float:
        return self.exchange.exchanges * self.exchange.period_us / 1e6


class FleetServer:
    """The select loop over every vehicle's listener and connection (no signal handling).

    The sim link's carrier rule: a connection may carry several vehicles' frames, told apart
    by the MAVLink header's sysid (the simulator's frames carry 1+instance, and so do the
    controls answering them). A frame is routed to the vehicle of its sysid (one whose own
    connection is open; for another it is dropped and counted in ``dropped_frames``); a
    sysid this process does not serve stays with the vehicle whose port the connection came
    in on (a single-vehicle client need not set its sysid), counted in
    ``foreign_sysid_frames``. A vehicle's frames go out on the connection its latest frame came
    in on, all of one connection's frames of a wake-up in one ``sendall``; when that
    connection closes, the vehicles it carried go back to their own connections (their
    current state is sent there again). The vehicles whose steps fall due in one wake-up are
    stepped together (``sitl.block``).
    """

    def __init__(self, slots: list[Slot], clock=time.monotonic, block_min: int = BLOCK_MIN,
                 compiled_still: bool = False) -> None:
        self.slots = slots
        self.clock = clock
        self.phase0_s = clock()  # the common phase of every vehicle's real-time schedule
        self.stepper = BlockStepper(block_min, compiled_still)
        self.by_sysid: dict = {}
        self.dropped_frames = 0
        self.foreign_sysid_frames = 0

    def _aligned(self, now: float, period_s: float) -> float:
        """The first instant of the common schedule at or after ``now``."""
        if period_s <= 0.0:
            return now
        return self.phase0_s + math.ceil((now - self.phase0_s) / period_s - 1e-9) * period_s

    def _connect(self, slot: Slot) -> None:
        conn, addr = slot.listener.accept()
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        conn.settimeout(None)  # blocking: recv only after select() saw it readable, sendall whole
        slot.conn = slot.carrier = Link(conn, slot)
        ex = slot.exchange
        print(f"sitl {slot.config.instance}: controller connected from {addr[0]}:{addr[1]} "
              f"at t={ex.time_usec / 1e6:.3f}s", flush=True)
        now = self.clock()
        slot.pacer.anchor(slot.sim_s(), self._aligned(now, slot.period_wall_s))
        slot.due_s = now  # the current state, at once: the new controller takes over from here

    def _lose(self, slot: Slot, reason: str) -> None:
        """``slot``'s own connection is gone: it waits, frozen, for the next; the vehicles its
        connection carried go back to their own."""
        link = slot.conn
        if slot.pending is not None:  # controls that arrived are flown, as they would be at once
            self._step([slot])
        if link is not None:
            link.sock.close()
        slot.conn = slot.carrier = None
        slot.due_s = None
        slot.deadline_s = math.inf
        print(f"sitl {slot.config.instance}: controller lost at t={slot.exchange.time_usec / 1e6:.3f}s ({reason})",
              flush=True)
        if link is None:
            return
        now = self.clock()
        for other in self.slots:
            if other.carrier is link:
                other.carrier = other.conn
                if other.due_s is None and other.pending is None:  # its state went out on the lost link
                    other.due_s = now

    def _read(self, link: Link) -> None:
        owner = link.owner
        try:
            data = link.sock.recv(RECV_BYTES)
        except (BlockingIOError, InterruptedError):
            return
        except OSError as exc:
            self._lose(owner, "disconnected" if isinstance(exc, ConnectionResetError)
                       else f"connection error: {exc.strerror or exc}")
            return
        if not data:
            self._lose(owner, "disconnected")
            return
        by_sysid = self.by_sysid
        for sysid, m in link.reader.feed_routed(data):
            slot = by_sysid.get(sysid)
            if slot is None:
                slot = owner
                self.foreign_sysid_frames += 1
            elif slot.conn is None:
                self.dropped_frames += 1
                continue
            else:
                slot.carrier = link
            ex = slot.exchange
            if m.__class__ is not Controls:  # a COMMAND_LONG or PARAM_SET, after any step it follows
                if slot.pending is not None:
                    self._step([slot])
                ex.command(m)
                print_notices(ex)
            elif slot.due_s is None and slot.pending is None and m.time_usec == ex.time_usec:
                slot.pending = m
                now = self.clock()
                sim_s = (ex.exchanges + 1) * ex.period_us / 1e6
                slot.due_s = now + slot.pacer.delay_s(sim_s, now)
                slot.deadline_s = math.inf
                word = slot.pacer.keeping_up(sim_s, now)
                if word is not None:  # each vehicle's ground station is told; the log has every line
                    ex.report_speed(word, slot.pacer.behind)
                    print_notices(ex)
                    if slot.pacer.behind and leave_realtime():
                        print("sitl: behind real time: left the real-time policy (SCHED_OTHER)", flush=True)

    def _step(self, slots: list) -> None:
        """Answer the pending controls of ``slots``, in one block step."""
        exchanges = [s.exchange for s in slots]
        self.stepper.answer(exchanges, [s.pending for s in slots])
        for s in slots:
            s.pending = None
        for ex in exchanges:
            if ex.notices:
                print_notices(ex)

    def _send(self, due: list, now: float) -> None:
        """The states of ``due`` out, one ``sendall`` per connection."""
        links = []
        for slot in due:
            slot.due_s = None
            link = slot.carrier
            if not link.out:
                links.append(link)
            link.out.append(slot.exchange.frames)
        for link in links:
            data = b"".join(link.out)
            link.out.clear()
            if link.owner.conn is not link:
                continue  # closed meanwhile: its vehicles went back to their own connections
            try:
                link.sock.sendall(data)
            except OSError as exc:
                self._lose(link.owner, "disconnected" if isinstance(exc, (ConnectionResetError, BrokenPipeError))
                           else f"connection error: {exc.strerror or exc}")
        for slot in due:
            if slot.due_s is None and slot.conn is not None:  # sent (else lost, or to go out again)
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
            rlist.append(slot.conn.sock)
            due = slot.due_s
            t = due if due is not None else slot.deadline_s
            if t < wake:
                wake = t
        readable = select.select(rlist, [], [], max(0.0, wake - now))[0]
        if readable:
            ready = set(readable)
            for slot in self.slots:
                if slot.conn is None:
                    if slot.listener in ready:
                        self._connect(slot)
                elif slot.conn.sock in ready:
                    self._read(slot.conn)
        now = self.clock()
        due = []
        for slot in self.slots:
            if slot.conn is None:
                continue
            if slot.due_s is not None:
                if slot.due_s <= now:
                    due.append(slot)
            elif slot.pending is None and now >= slot.deadline_s:
                self._lose(slot, f"no controls for {slot.config.lost_timeout_s:g} s")
        if due:
            stepping = [s for s in due if s.pending is not None]
            if stepping:
                self._step(stepping)
            self._send(due, now)

    def close(self) -> None:
        for slot in self.slots:
            pending = slot.pending  # controls that arrived are flown (the truth log has them), unless
            if pending is not None and pending.time_usec == slot.exchange.time_usec:  # a signal cut their step
                self._step([slot])
            for sock in (slot.conn.sock if slot.conn is not None else None, slot.listener):
                if sock is not None:
                    sock.close()
            slot.conn = slot.carrier = slot.listener = None


def serve_many(configs: list[SitlConfig]) -> int:
    """Run the vehicles of ``configs`` in this process until SIGTERM/SIGINT; returns 0."""
    ports = [c.port for c in configs]
    if len(set(ports)) != len(ports):
        raise SitlError("two vehicles of one simulator process have the same --instance")
    slots: list[Slot] = []
    old_term = signal.signal(signal.SIGTERM, on_shutdown_signal)
    old_int = signal.signal(signal.SIGINT, on_shutdown_signal)
    kernel = kernel_for(configs[0].jit, len(configs))
    server = FleetServer(slots, block_min=configs[0].block_min, compiled_still=kernel is not None)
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
            if kernel is not None:
                slots[-1].exchange.motors_steps = kernel
            slots[-1].listener = listener
        server.by_sysid = {slot.config.sysid: slot for slot in slots}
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
    steps = sum(slot.exchange.exchanges for slot in slots)
    stepper = server.stepper
    print(f"sitl: {steps} vehicle steps, {stepper.block_steps} of them in blocks, {stepper.compiled_steps} "
          f"compiled; sim link frames "
          f"dropped {server.dropped_frames}, of another sysid {server.foreign_sysid_frames}", flush=True)
    return truth_status([slot.truth for slot in slots])
