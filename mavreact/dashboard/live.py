"""The live dashboard loop: read MAVLink, keep a tracker, draw ~10 times a second.

``LiveDashboard`` owns no connection: it is handed pymavlink ``mavutil`` connections (or
anything with ``recv_msg()``, ``mav`` and optionally ``fd``). On a terminal it draws with
``rich.live.Live`` and reads keys in cbreak mode (``q`` quits, tab and 1-9 select a vehicle),
always restoring the terminal; otherwise it prints one plain line per vehicle per second.
Drawing happens at the refresh rate, never per message, and only what the screen shows is
snapshot and drawn (``views.on_screen``); over the bus (whole frames, ``recv_gives_whole_frames``)
the frames of a vehicle off screen are not decoded either, beyond its heartbeat (their header's
sequence number still counts for loss): so a fleet larger than the screen costs what the screen
shows, not what the fleet sends.
"""
from __future__ import annotations

import os
import select
import signal
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any, TextIO

from mavreact.contract import MAV_AUTOPILOT_INVALID, MAV_TYPE_GCS

from .tracker import TelemetryTracker
from .views import on_screen, plain_line, render_dashboard

REFRESH_HZ = 10.0
# Drawing is held to this share of one core: a draw that costs more than DRAW_CPU_SHARE of its
# period stretches the period (its cost smoothed over the last draws), down to MIN_REFRESH_HZ.
# What is drawn follows the screen, not the fleet; this bounds a slow terminal or a big one too.
DRAW_CPU_SHARE = 0.05
MIN_REFRESH_HZ = 2.0
HEARTBEAT_S = 1.0
PLAIN_PERIOD_S = 1.0
MAX_MESSAGES_PER_POLL = 2000
MAV_STATE_ACTIVE = 4
PARAMS_PERIOD_S = 0.5  # how often the parameters still wanted are looked for
MSGID_HEARTBEAT = 0


class LiveDashboard:
    """The dashboard over ``connections``.

    ``sysids``: show only these vehicles; ``tlog``: a ``TlogWriter`` that gets every frame
    received and sent; ``out``: where to draw (default stdout); ``interactive``: draw with
    rich and read keys (default: whether ``out`` and stdin are terminals).
    Use ``run()`` for the whole session, or ``with dash: dash.step(timeout_s)`` to embed it.
    """

    def __init__(self, connections: Sequence[Any], sysids: Sequence[int] | None = None, tlog: Any = None,
                 out: TextIO | None = None, interactive: bool | None = None,
                 refresh_hz: float = REFRESH_HZ, clock: Callable[[], float] = time.monotonic) -> None:
        self.connections = list(connections)
        self.tracker = TelemetryTracker(sysids)
        self.tlog = tlog
        self.out = out or sys.stdout
        if interactive is None:
            interactive = is_terminal(self.out) and is_terminal(sys.stdin)
        self.interactive = interactive
        self.period_s = 1.0 / refresh_hz
        self.clock = clock
        self.selected: int | None = None
        self.quit = False
        self._next_draw = 0.0
        self.draw_cost_s = 0.0  # CPU seconds of a draw, smoothed (``draw_period_s``)
        self._next_heartbeat = 0.0
        self._next_plain = 0.0
        self._live = None
        self._console = None
        self._tty_state = None
        self._old_sigterm = None
        self.frames_drawn = 0
        self.frames_skipped = 0  # frames of vehicles off screen left undecoded
        self._drawn: frozenset[int] | None = None  # the vehicles on screen at the last draw (None: all)
        self._next_params = 0.0
        if tlog is not None:
            from mavreact.flightlog.tlog import log_outgoing
            for c in self.connections:
                log_outgoing(c, tlog)

    # ---- session ----------------------------------------------------------------------
    def __enter__(self) -> LiveDashboard:
        if self.interactive:
            from rich.console import Console
            from rich.live import Live
            self._console = Console(file=self.out)
            self._enter_cbreak()
            self._live = Live(console=self._console, auto_refresh=False, screen=False,
                              redirect_stdout=False, redirect_stderr=False, transient=False)
            self._live.start()
        return self

    def __exit__(self, *exc: object) -> None:
        try:
            if self._live is not None:
                self._live.stop()
                self._live = None
        finally:
            self._leave_cbreak()

    def run(self, duration_s: float | None = None) -> int:
        """Until ``q``, Ctrl-C, SIGTERM or ``duration_s`` wall seconds; returns 0, or 1 when a
        ``duration_s`` run never heard its vehicle (a wrong ``--sysid`` when it heard others, or
        none at all: said in one line on stderr)."""
        self._old_sigterm = signal.signal(signal.SIGTERM, self._on_sigterm) if _main_thread() else None
        end = None if duration_s is None else self.clock() + duration_s
        try:
            with self:
                while not self.quit and (end is None or self.clock() < end) and not self._tlog_failed():
                    self.step(self.period_s)
        except KeyboardInterrupt:
            pass
        finally:
            if self._old_sigterm is not None:
                signal.signal(signal.SIGTERM, self._old_sigterm)
            if self.tlog is not None:
                self.tlog.flush()
        if self._tlog_failed():
            err = self.tlog.error
            print(f"mavreact dashboard: error: --tlog {self.tlog.path}: cannot write ({err.strerror or err}); "
                  f"the {self.tlog.records} frames before are kept", file=sys.stderr)
            return 1
        t = self.tracker
        if duration_s is not None and not t.sysids and t.ignored:
            print(f"mavreact dashboard: error: no heartbeat from sysid {', '.join(map(str, t.wanted))} "
                  f"within {duration_s:g} s (heard sysid {', '.join(map(str, sorted(t.ignored)))}); check --sysid",
                  file=sys.stderr)
            return 1
        if duration_s is not None and not t.sysids:
            which = f" sysid {', '.join(map(str, t.wanted))}" if t.wanted else ""
            print(f"mavreact dashboard: error: no vehicle{which} heard within {duration_s:g} s: is the vehicle "
                  "running (mavreact up) and is --connect (or --zenoh) right?", file=sys.stderr)
            return 1
        return 0

    def _tlog_failed(self) -> bool:
        return self.tlog is not None and getattr(self.tlog, "error", None) is not None

    def _on_sigterm(self, signum: int, frame: Any) -> None:
        self.quit = True

    # ---- one iteration ----------------------------------------------------------------
    def step(self, timeout_s: float) -> None:
        """Wait up to ``timeout_s`` for input, take every message there is, answer keys,
        send our heartbeat and parameter requests when due, draw when due."""
        self._wait(min(timeout_s, max(0.0, self._next_draw - self.clock())))
        now = self.clock()
        for c in self.connections:
            self._drain(c, now)
        if self.interactive:
            self._read_keys()
        if now >= self._next_heartbeat:
            self._next_heartbeat = now + HEARTBEAT_S
            for c in self.connections:
                c.mav.heartbeat_send(MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID, 0, 0, MAV_STATE_ACTIVE)
        if now >= self._next_params:
            self._next_params = now + PARAMS_PERIOD_S
            for sysid, name in self.tracker.params_to_request(now):
                for c in self.connections:
                    c.mav.param_request_read_send(sysid, 1, name.encode(), -1)
        if now >= self._next_draw:
            c0 = time.process_time()
            self.draw(now)
            cost = time.process_time() - c0
            self.draw_cost_s = cost if not self.draw_cost_s else 0.7 * self.draw_cost_s + 0.3 * cost
            self._next_draw = now + self.draw_period_s()

    def draw_period_s(self) -> float:
        """The wall seconds to the next draw: the refresh period, stretched so that drawing
        stays within ``DRAW_CPU_SHARE`` of a core (at least ``MIN_REFRESH_HZ``)."""
        return min(max(self.period_s, 1.0 / MIN_REFRESH_HZ), max(self.period_s, self.draw_cost_s / DRAW_CPU_SHARE))

    def feed(self, msg: Any) -> None:
        """A message someone else received (when the dashboard shares a connection)."""
        self.tracker.feed(msg, self.clock())
        if self.tlog is not None:
            self.tlog.write_message(msg)

    def draw(self, now: float) -> None:
        if self._live is not None:
            width, height = self._console.size
            sysids = self.tracker.sysids
            shown = on_screen(sysids, height, self.selected)
            snapshot = self.tracker.snapshot(now, shown)
            self._live.update(render_dashboard(snapshot, width, height, self.selected, self.tracker.waiting_text(),
                                               total=len(sysids)), refresh=True)
            self._drawn = frozenset(shown) if len(shown) < len(sysids) else None
            self.frames_drawn += 1
        elif not self.interactive and now >= self._next_plain:
            snapshot = self.tracker.snapshot(now)
            self._next_plain = now + PLAIN_PERIOD_S
            for v in snapshot.vehicles:
                print(plain_line(v), file=self.out)
            if not snapshot.vehicles:
                print(self.tracker.waiting_text(), file=self.out)
            self.out.flush()
            self.frames_drawn += 1

    def _drain(self, connection: Any, now: float) -> None:
        # pymavlink UDP, or a link whose recv() returns whole frames (the zenoh bus's FleetLink)
        if getattr(connection, "recv_gives_whole_frames", False) and self._drawn is not None and self.tlog is None:
            self._drain_frames_on_screen(connection, now, self._drawn)
            return
        if _is_udp(connection) or getattr(connection, "recv_gives_whole_frames", False):
            self._drain_datagrams(connection, now)
            return
        for _ in range(MAX_MESSAGES_PER_POLL):
            msg = connection.recv_msg()
            if msg is None:
                return
            self._take(msg, now)

    def _drain_datagrams(self, connection: Any, now: float) -> None:
        """pymavlink UDP: whole datagrams through ``parse_buffer``, skipping ``recv_msg``'s
        per-message bookkeeping (a third of the cost); ``recv`` still records the peer."""
        mav = connection.mav
        mav.robust_parsing = True
        count = 0
        while count < MAX_MESSAGES_PER_POLL:
            data = connection.recv()
            if not data:
                return
            try:
                msgs = mav.parse_buffer(data) or ()
            except Exception:  # a frame pymavlink cannot decode: drop it, keep going
                continue
            for msg in msgs:
                self._take(msg, now)
            count += len(msgs) or 1

    def _drain_frames_on_screen(self, connection: Any, now: float, drawn: frozenset[int]) -> None:
        """Whole MAVLink 2 frames, one per ``recv``: decoded when their vehicle is on screen
        (or it is a heartbeat: who is there, and in which mode), else only counted by their
        header (``tracker.skip``)."""
        mav = connection.mav
        mav.robust_parsing = True
        skip = self.tracker.skip
        for _ in range(MAX_MESSAGES_PER_POLL):
            data = connection.recv()
            if not data:
                return
            if (len(data) > 9 and data[0] == 0xFD and data[5] not in drawn
                    and (data[7] | data[8] << 8 | data[9] << 16) != MSGID_HEARTBEAT):
                skip(data[5], data[6], data[4], now)
                self.frames_skipped += 1
                continue
            try:
                msgs = mav.parse_buffer(data) or ()
            except Exception:  # a frame pymavlink cannot decode: drop it, keep going
                continue
            for msg in msgs:
                self._take(msg, now)

    def _take(self, msg: Any, now: float) -> None:
        if msg.get_type() == "BAD_DATA":
            return
        self.tracker.feed(msg, now)
        if self.tlog is not None:
            self.tlog.write_message(msg)

    def _wait(self, timeout_s: float) -> None:
        fds = [c.fd for c in self.connections if isinstance(getattr(c, "fd", None), int)]
        if self.interactive:
            fds.append(sys.stdin.fileno())
        if fds:
            try:
                select.select(fds, [], [], timeout_s)
            except (OSError, ValueError):
                time.sleep(timeout_s)
        else:
            time.sleep(timeout_s)

    # ---- keys -------------------------------------------------------------------------
    def _read_keys(self) -> None:
        fd = sys.stdin.fileno()
        while select.select([fd], [], [], 0)[0]:
            data = os.read(fd, 64)
            if not data:
                return
            for ch in data.decode(errors="ignore"):
                self.key(ch)

    def key(self, ch: str) -> None:
        """Act on one key: ``q`` quits, tab cycles the selected vehicle, 1-9 pick one."""
        sysids = self.tracker.sysids
        if ch in ("q", "Q"):
            self.quit = True
        elif ch == "\t" and sysids:
            i = sysids.index(self.selected) + 1 if self.selected in sysids else 1
            self.selected = sysids[i % len(sysids)]
        elif ch.isdigit() and ch != "0" and int(ch) <= len(sysids):
            self.selected = sysids[int(ch) - 1]

    def _enter_cbreak(self) -> None:
        if not is_terminal(sys.stdin):
            return
        import termios
        import tty
        fd = sys.stdin.fileno()
        self._tty_state = termios.tcgetattr(fd)
        tty.setcbreak(fd)

    def _leave_cbreak(self) -> None:
        if self._tty_state is not None:
            import termios
            termios.tcsetattr(sys.stdin.fileno(), termios.TCSADRAIN, self._tty_state)
            self._tty_state = None


def _is_udp(connection: Any) -> bool:
    try:
        from pymavlink import mavutil
    except ImportError:  # pragma: no cover
        return False
    return isinstance(connection, mavutil.mavudp)


def is_terminal(stream: Any) -> bool:
    """Whether ``stream`` is a terminal (False for anything without a working ``isatty``)."""
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


def _main_thread() -> bool:
    import threading
    return threading.current_thread() is threading.main_thread()
