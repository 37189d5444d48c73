"""The simulator process's IO: TCP server on 127.0.0.1:4560+I and the lockstep loop.

One controller at a time (others wait in the listen backlog). Per exchange: one
``sendall`` of the state's frames, then ``recv`` of whatever arrived until the controls
answering that state are in (at ``--speed max`` spinning briefly first, ``sitl.busypoll``);
then one exchange step, pacing, and the next state. A
controller that disconnects or sends no answer for ``lost_timeout_s`` of wall time is
dropped (``sitl: controller lost at t=...s``); sim time stays frozen until the next one
connects, which receives the current state and takes over where the vehicle is.
SIGTERM/SIGINT close the sockets, finish the truth CSV and return 0.

The sim-time gate (``sitl.gate``, commands ``gate ...`` on the fixture's UDP socket): before
sending a state at or after the gate's hold time the loop holds (``hold_session``): no state
goes out, a HEARTBEAT does every ``HELD_HEARTBEAT_S``, the controller's commands are applied and
the UDP socket is served until a ``gate run``/``gate go`` lets it go on. Pacing starts afresh
after a hold (``Pacer.anchor``), so ``--speed X`` never runs a burst to catch the hold up.
"""
from __future__ import annotations

import errno
import select
import signal
import socket
import sys
import time

from .busypoll import BusyPoll, settle_gc
from .compiled import kernel_for
from .exchange import Exchange, SitlConfig
from .gate import HELD_HEARTBEAT_S, Gate
from .pacing import Pacer, format_speed, leave_realtime
from .truth_log import TruthLog, truth_status
from .wire import Controls, ControlsReader, Encoder, encode_heartbeat

RECV_BYTES = 65536


class SitlError(ValueError):
    """A problem the user can fix (bad argument, port taken); printed as one line."""


class Shutdown(BaseException):
    """Raised by the SIGTERM/SIGINT handler to leave any blocking call at once."""


def on_shutdown_signal(signum, frame):  # noqa: ARG001 - signal handler signature
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    raise Shutdown()


def open_listener(host: str, port: int) -> socket.socket:
    """A listening TCP socket (SO_REUSEADDR); a taken port becomes a one-line ``SitlError``."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        if exc.errno == errno.EADDRINUSE:
            raise SitlError(f"tcp {host}:{port} is already in use (is another sitl instance running?)") from None
        raise SitlError(f"cannot listen on tcp {host}:{port}: {exc.strerror}") from None
    sock.listen(4)
    return sock


def start_line(config: SitlConfig) -> str:
    return (f"sitl instance {config.instance} listening on tcp {config.host}:{config.port} "
            f"(airframe {config.airframe.name}, {config.rate_hz:g} Hz exchange, "
            f"{config.physics_rate_hz:g} Hz physics, speed {format_speed(config.speed)})")


def open_rig_socket(host: str, port: int) -> socket.socket | None:
    """The calibration fixture's UDP socket (``sitl.rig``) on the simulator's port number, or
    None when that UDP port is taken (the simulator runs without the fixture then)."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind((host, port))
    except OSError:
        sock.close()
        return None
    sock.setblocking(False)
    return sock


def serve_rig(sock: socket.socket | None, exchange: Exchange, gate: Gate | None = None) -> None:
    """Answer the fixture commands waiting on ``sock``, and the gate's (``gate ...``, when the
    simulator has one; a hold's answer comes when held: ``answer_held``). Never blocks."""
    if sock is None:
        return
    while True:
        try:
            data, addr = sock.recvfrom(512)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            return
        text = data.decode("utf-8", "replace")
        words = text.split()
        if words and words[0].lower() == "gate":
            reply = (gate.command(words[1:], exchange.time_usec, addr) if gate is not None
                     else "error: this simulator has no gate")
        else:
            reply = exchange.rig.command(text, exchange.x)
        if reply is not None:
            send_reply(sock, reply, addr)


def accept_serving_rig(listener: socket.socket, rig_sock: socket.socket | None, exchange: Exchange,
                       gate: Gate) -> tuple[socket.socket, tuple]:
    """The next controller's connection; meanwhile the fixture's and the gate's commands are
    answered (``gate status`` before any controller connects, a ``gate hold`` set in advance)."""
    if rig_sock is None:
        return listener.accept()
    while True:
        try:
            ready = select.select([listener, rig_sock], [], [])[0]
        except InterruptedError:
            continue
        if rig_sock in ready:
            serve_rig(rig_sock, exchange, gate)
        if listener in ready:
            return listener.accept()


def print_notices(exchange: Exchange) -> None:
    """The exchange's lines for the simulator's stdout, printed and cleared."""
    for line in exchange.notices:
        print(line, flush=True)
    exchange.notices.clear()


def send_reply(sock: socket.socket, text: str, addr) -> None:
    try:
        sock.sendto(text.encode(), addr)
    except OSError:
        pass


def hold_session(conn: socket.socket, reader: ControlsReader, exchange: Exchange, gate: Gate,
                 rig_sock: socket.socket) -> str | None:
    """Held before the state at ``exchange.time_usec`` until the gate lets go (``sitl.gate``):
    the holder answered, a heartbeat on the sim link every ``HELD_HEARTBEAT_S``, the
    controller's commands applied (what it sent before a ``gate run`` acts on the next state:
    the sim link is read before each UDP command). None when let go, else why the controller
    is lost."""
    answer = gate.hold(exchange.time_usec)
    if gate.waiter is not None:
        send_reply(rig_sock, answer, gate.waiter)
    own = exchange.encoder  # its own sequence numbers: the states' stay unbroken
    beat = encode_heartbeat(Encoder(own.sysid, own.compid))
    next_beat = 0.0
    monotonic = time.monotonic
    while gate.held:
        now = monotonic()
        if now >= next_beat:
            conn.sendall(beat)
            next_beat = now + HELD_HEARTBEAT_S
        ready = select.select((conn, rig_sock), (), (), max(next_beat - monotonic(), 0.0))[0]
        if conn in ready or rig_sock in ready:
            while select.select((conn,), (), (), 0.0)[0]:
                data = conn.recv(RECV_BYTES)
                if not data:
                    return "disconnected"
                for m in reader.feed(data):
                    if m.__class__ is not Controls:  # controls: an old state's, already answered
                        exchange.command(m)
                for line in exchange.notices:
                    print(line, flush=True)
                exchange.notices.clear()
        if rig_sock in ready:
            serve_rig(rig_sock, exchange, gate)
            if gate.due(exchange.time_usec):  # ``gate run T`` with T not after now: held again at once
                answer = gate.hold(exchange.time_usec)
                if gate.waiter is not None:
                    send_reply(rig_sock, answer, gate.waiter)
    return None


RIG_POLL_MASK = 63  # look at the fixture's socket every 64 exchanges


def run_session(conn: socket.socket, exchange: Exchange, pacer: Pacer, lost_timeout_s: float,
                rig_sock: socket.socket | None = None, gate: Gate | None = None) -> str:
    """Serve one controller until it is lost; returns why (one short phrase).

    At ``--speed max`` the wait for controls first spins for a moment (``sitl.busypoll``) when
    this process may use more than one CPU: the answer usually lands within it."""
    conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    conn.settimeout(None)  # blocking; the lost deadline is kept with select below
    poll = BusyPoll() if pacer.speed is None else None
    reader = ControlsReader()
    monotonic, sleep, wait = time.monotonic, time.sleep, select.select
    recv, sendall, answer, prepare = conn.recv, conn.sendall, exchange.answer, exchange.prepare
    period_s = exchange.period_us / 1e6
    pacer.anchor(exchange.exchanges * period_s, monotonic())
    spin = poll is not None and poll.allowed
    if rig_sock is None:
        gate = None  # no UDP socket: nobody could let it go
    try:
        if gate is not None and gate.due(exchange.time_usec):
            why = hold_session(conn, reader, exchange, gate, rig_sock)
            if why is not None:
                return why
            pacer.anchor(exchange.exchanges * period_s, monotonic())
        sendall(exchange.frames)
        prepare()  # while the controller works on the state
        deadline = monotonic() + lost_timeout_s
        while True:
            data = poll.recv(conn, RECV_BYTES) if spin else None
            if data is None:
                remaining = deadline - monotonic()
                if remaining <= 0.0 or not wait((conn,), (), (), remaining)[0]:
                    return f"no controls for {lost_timeout_s:g} s"
                data = recv(RECV_BYTES)
            if not data:
                return "disconnected"
            answered = False
            for m in reader.feed(data):
                if m.__class__ is Controls:
                    if answer(m):
                        answered = True
                else:  # a COMMAND_LONG: a motor failure to inject
                    exchange.command(m)
            if exchange.notices:
                print_notices(exchange)
            if answered:  # else something else arrived (heartbeat, stale controls, garbage): keep the deadline
                if gate is not None and gate.due(exchange.time_usec):
                    why = hold_session(conn, reader, exchange, gate, rig_sock)
                    if why is not None:
                        return why
                    pacer.anchor(exchange.exchanges * period_s, monotonic())
                if pacer.speed is not None:
                    sim_s = exchange.exchanges * period_s
                    delay = pacer.delay_s(sim_s, monotonic())
                    if delay > 0.0:
                        sleep(delay)
                    word = pacer.keeping_up(sim_s, monotonic())
                    if word is not None:  # goes out with the next state
                        exchange.report_speed(word, pacer.behind)
                        print_notices(exchange)
                        if pacer.behind and leave_realtime():
                            print("sitl: behind real time: left the real-time policy (SCHED_OTHER)", flush=True)
                sendall(exchange.frames)
                prepare()
                deadline = monotonic() + lost_timeout_s
                if rig_sock is not None and not exchange.exchanges & RIG_POLL_MASK:
                    serve_rig(rig_sock, exchange, gate)
                if poll is not None and not exchange.exchanges & 255:
                    spin = poll.allowed
    except (ConnectionResetError, BrokenPipeError):
        return "disconnected"
    except OSError as exc:
        return f"connection error: {exc.strerror or exc}"


def serve(config: SitlConfig) -> int:
    """Run the simulator process until SIGTERM/SIGINT; returns the exit status (0)."""
    listener = open_listener(config.host, config.port)
    rig_sock = open_rig_socket(config.host, config.port)
    truth = None
    conn = None
    old_term = signal.signal(signal.SIGTERM, on_shutdown_signal)
    old_int = signal.signal(signal.SIGINT, on_shutdown_signal)
    try:
        if config.truth_csv is not None:
            try:
                truth = TruthLog(config.truth_csv)
            except OSError as exc:
                raise SitlError(f"--truth-csv: cannot write {config.truth_csv}.part ({exc.strerror})") from None
        exchange = Exchange(config, truth)
        kernel = kernel_for(config.jit, 1)
        if kernel is not None:
            exchange.motors_steps = kernel
        pacer = Pacer(config.speed)
        gate = Gate(config.hold_at_s)
        settle_gc()
        print(start_line(config), flush=True)
        while True:
            conn, addr = accept_serving_rig(listener, rig_sock, exchange, gate)
            print(f"sitl: controller connected from {addr[0]}:{addr[1]} at t={exchange.time_usec / 1e6:.3f}s",
                  flush=True)
            reason = run_session(conn, exchange, pacer, config.lost_timeout_s, rig_sock, gate)
            conn.close()
            conn = None
            print(f"sitl: controller lost at t={exchange.time_usec / 1e6:.3f}s ({reason})", flush=True)
    except Shutdown:
        pass
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        if conn is not None:
            conn.close()
        listener.close()
        if rig_sock is not None:
            rig_sock.close()
        if truth is not None:
            truth.close()
        signal.signal(signal.SIGTERM, old_term)
        signal.signal(signal.SIGINT, old_int)
    sys.stdout.flush()
    return truth_status([truth])
