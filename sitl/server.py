"""The simulator process's IO: TCP server on 127.0.0.1:4560+I and the lockstep loop.

One controller at a time (others wait in the listen backlog). Per exchange: one
``sendall`` of the state's frames, then ``recv`` of whatever arrived until the controls
answering that state are in (at ``--speed max`` spinning briefly first, ``sitl.busypoll``);
then one exchange step, pacing, and the next state. A
controller that disconnects or sends no answer for ``lost_timeout_s`` of wall time is
dropped (``sitl: controller lost at t=...s``); sim time stays frozen until the next one
connects, which receives the current state and takes over where the vehicle is.
SIGTERM/SIGINT close the sockets, finish the truth CSV and return 0.
"""
from __future__ import annotations

import errno
import select
import signal
import socket
import sys
import time

from .busypoll import BusyPoll, settle_gc
from .exchange import Exchange, SitlConfig
from .pacing import Pacer, format_speed
from .truth_log import TruthLog, truth_status
from .wire import Controls, ControlsReader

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


def serve_rig(sock: socket.socket | None, exchange: Exchange) -> None:
    """Answer the fixture commands waiting on ``sock`` (never blocks)."""
    if sock is None:
        return
    while True:
        try:
            data, addr = sock.recvfrom(512)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            return
        reply = exchange.rig.command(data.decode("utf-8", "replace"), exchange.x)
        try:
            sock.sendto(reply.encode(), addr)
        except OSError:
            pass


RIG_POLL_MASK = 63  # look at the fixture's socket every 64 exchanges


def run_session(conn: socket.socket, exchange: Exchange, pacer: Pacer, lost_timeout_s: float,
                rig_sock: socket.socket | None = None) -> str:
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
    try:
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
                for line in exchange.notices:
                    print(line, flush=True)
                exchange.notices.clear()
            if answered:  # else something else arrived (heartbeat, stale controls, garbage): keep the deadline
                if pacer.speed is not None:
                    delay = pacer.delay_s(exchange.exchanges * period_s, monotonic())
                    if delay > 0.0:
                        sleep(delay)
                sendall(exchange.frames)
                prepare()
                deadline = monotonic() + lost_timeout_s
                if rig_sock is not None and not exchange.exchanges & RIG_POLL_MASK:
                    serve_rig(rig_sock, exchange)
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
        pacer = Pacer(config.speed)
        settle_gc()
        print(start_line(config), flush=True)
        while True:
            conn, addr = listener.accept()
            print(f"sitl: controller connected from {addr[0]}:{addr[1]} at t={exchange.time_usec / 1e6:.3f}s",
                  flush=True)
            reason = run_session(conn, exchange, pacer, config.lost_timeout_s, rig_sock)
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
