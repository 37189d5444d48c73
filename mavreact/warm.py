"""Warm starts: ``python -m mavreact CMD ...`` children forked from a process that has already
imported what they import, instead of a fresh interpreter each (a campaign's runs).

A campaign run is three processes (``fly``, its simulator, its controller), and each fresh one
pays 0.8-1.4 s of imports (numpy, pymavlink, the vehicle): seconds of a 2-core machine per run.
Here they are forked instead, and each child then runs the same entry point as
``python -m mavreact ARGS`` would (``mavreact.cli.main(ARGS)``), so a run is still three real
processes talking MAVLink over real sockets, each with a new simulation; only the imports are
shared (a module's import-time state is all a child inherits: nothing has flown in the process
forked from).

- :class:`WarmServer` (one per campaign worker process, :func:`server`): a process
  ``python -m mavreact.warm`` that preloads (:data:`PRELOAD`) and then, asked on its stdin (one
  JSON line: the mavreact arguments, log, environment, directory, CPU), forks a child and says its
  pid, then its exit status, on its stdout. Its stdin closed (the worker gone, however: even
  SIGKILL) or SIGTERM: it stops its children (SIGTERM to each one's process group, then SIGKILL,
  as ``processes.stop_groups``) and exits. A dask worker is multi-threaded and may not fork; the
  server is single-threaded.
- The forked child (:func:`fork_main`) is made what a spawned one is: its own session,
  ``PR_SET_PDEATHSIG`` (SIGTERM when its parent dies), stdin from /dev/null and stdout and stderr
  to its log (unbuffered, ``PYTHONUNBUFFERED=1``), every other inherited descriptor released (the
  server's closed; in a nested fork, ``fly``'s replaced by /dev/null: its Python objects may close
  them later and must not close another file then),
  signal handlers back to their defaults (SIGINT: KeyboardInterrupt), its environment, directory,
  ``sys.argv`` and CPU affinity, numpy's global random state reseeded; its command line in
  ``/proc/PID/cmdline`` (``ps``) is its own (rewritten in place, as ``setproctitle`` does). At
  its end it waits for its threads and runs ``atexit`` as an interpreter's exit does.
- In every forked child (:func:`install`; ``MAVREACT_WARM=1`` in its environment says it is one),
  ``processes.spawn`` forks a ``python -m mavreact`` child the same way from the calling process
  when that process has no other thread (``fly`` starting its simulator and controller):
  :func:`fork_spawn`, a :class:`ForkedProcess` with ``Popen``'s ``pid``, ``poll``, ``wait``.
"""
from __future__ import annotations

import atexit
import contextlib
import io
import json
import os
import select
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path

from mavreact import processes

ENV = "MAVREACT_WARM"
AUDIT_ENV = "MAVREACT_WARM_AUDIT"  # "1": a child says on stderr which modules it imported after the fork
STOP_GRACE_S = 5.0
READY_TIMEOUT_S = 120.0
TITLE_ROOM = 8192  # bytes of the server's command line that children rewrite into their own
# what fly, the simulator and the controller import (measured with -X importtime): imported once
PRELOAD = (
    "numpy", "numpy.random", "pymavlink.mavutil", "pymavlink.dialects.v20.common", "json", "statistics", "shlex",
    "sitl.server", "sitl.cli", "sitl.air", "sitl.pacing", "sitl.input_file",
    "mavreact.cli", "mavreact.launcher", "mavreact.processes", "mavreact.contract", "mavreact.input_file",
    "mavreact.out_dir", "mavreact.controller_option",
    "mavreact.fly.orchestrator", "mavreact.fly.options", "mavreact.fly.progress", "mavreact.fly.areas",
    "mavreact.dashboard.live", "mavreact.flightlog.tlog", "mavreact.flightlog.report",
    "mavreact.flightlog.estimation", "mavreact.flightlog.figures", "mavreact.compare.output",
    "mavreact.ground.connection", "mavreact.ground.command_client", "mavreact.ground.mission_client",
    "mavreact.ground.param_client", "mavreact.ground.fault_spec",
    "mavreact.mission.files", "mavreact.mission.files.plan_areas", "mavreact.mission.count_limits",
    "mavreact.mission.fence", "mavreact.mission.terrain",
    "mavreact.control.controllers", "mavreact.estimation.estimator", "mavreact.estimation.in_air",
    "mavreact.estimation.log", "mavreact.estimation.options",
    "mavreact.vehicle.group", "mavreact.vehicle.build", "mavreact.vehicle.commander.failure_detector",
    "mavreact.vehicle.link.commands", "mavreact.vehicle.link.transport", "mavreact.vehicle.logger.flight_logger",
    "mavreact.vehicle.logger.law_log", "mavreact.vehicle.navigator.registry",
    "mavreact.vehicle.payload.gcs_handlers", "mavreact.vehicle.services.calibration",
    "mavreact.vehicle.services.ftp", "mavreact.vehicle.services.log_download",
    "mavreact.vehicle.link.handlers", "mavreact.vehicle.navigator.offboard_setpoints",
    "mavreact.vehicle.simlink.faults", "mavreact.bench.fleet_metrics", "mavreact.bench.ports", "mavreact.bus.launch",
    "encodings.idna", "encodings.ascii", "encodings.utf_8_sig", "mmap",
)


# ---- the forked child ------------------------------------------------------------------------
def mavreact_args(argv: Sequence[str]) -> list[str] | None:
    """The mavreact arguments of ``argv`` if it is ``[sys.executable, "-m", "mavreact", *args]``."""
    argv = list(argv)
    if len(argv) >= 3 and argv[0] == sys.executable and argv[1:3] == ["-m", "mavreact"]:
        return argv[3:]
    return None


def set_title(words: Sequence[str]) -> None:
    """This process's ``/proc/PID/cmdline`` (what ``ps`` shows) made ``words``, written over the
    memory of its original arguments (cut to their length: the server keeps room)."""
    try:
        import ctypes
        fields = Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()
        start, end = int(fields[45]), int(fields[46])  # arg_start, arg_end (fields 48, 49)
        room = end - start
        data = b"\0".join(w.encode(errors="replace") for w in words)[:room - 1]
        ctypes.memmove(start, data.ljust(room, b"\0"), room)
    except (OSError, ValueError, IndexError, AttributeError):
        pass


def _reset_signals() -> None:
    """Handlers as a fresh interpreter has them: SIGINT raises KeyboardInterrupt, every other
    handler set in Python back to the default; ignored signals stay ignored (as across exec)."""
    with contextlib.suppress(ValueError, OSError):
        signal.set_wakeup_fd(-1)
    for s in signal.valid_signals():
        try:
            h = signal.getsignal(s)
        except (ValueError, OSError):
            continue
        if s == signal.SIGINT:
            if h is not signal.SIG_IGN:
                signal.signal(s, signal.default_int_handler)
        elif callable(h) or h is None:
            with contextlib.suppress(ValueError, OSError):
                signal.signal(s, signal.SIG_DFL)


_RAW_FDS: set[int] = set()  # descriptors of this process no Python object owns: closed in a child


def _release_fds(null: int) -> None:
    """Every descriptor above 2 (but :data:`_RAW_FDS`, closed before) made /dev/null (``null``,
    closed here): what was open is released, and a Python object of the parent's that still holds the number (in a
    nested fork: ``fly``'s) may close it later and must not close another file then."""
    try:
        fds = [int(n) for n in os.listdir("/proc/self/fd")]
    except OSError:
        fds = list(range(3, 256))
    for fd in fds:
        if fd > 2 and fd != null:
            try:
                os.fstat(fd)  # not the directory listdir read
            except OSError:
                continue
            with contextlib.suppress(OSError):
                os.dup2(null, fd, inheritable=False)
    os.close(null)


def _become(args: list[str], log: str | None, append: bool, env: dict, cwd: str | None, cpu: int | None,
            parent: int) -> None:
    """In the forked child: the process ``python -m mavreact ARGS`` would be, up to running main."""
    os.setsid()
    processes.die_with_parent()
    if os.getppid() != parent:  # the parent died before PR_SET_PDEATHSIG took hold
        os._exit(143)
    _reset_signals()
    for fd in _RAW_FDS:
        with contextlib.suppress(OSError):
            os.close(fd)
    _RAW_FDS.clear()  # a child's own forks (fly's) must not close what these numbers are then
    null = os.open(os.devnull, os.O_RDWR)
    out = null if log is None else os.open(log, os.O_WRONLY | os.O_CREAT | (os.O_APPEND if append else os.O_TRUNC),
                                           0o666)
    os.dup2(null, 0)
    os.dup2(out, 1)
    os.dup2(out, 2)
    if out != null:
        os.close(out)
    _release_fds(null)
    if cpu is not None:
        with contextlib.suppress(OSError):
            os.sched_setaffinity(0, {cpu})
    if cwd is not None:
        os.chdir(cwd)
    os.environ.clear()
    os.environ.update(env)
    os.environ["PYTHONUNBUFFERED"] = "1"
    enc = sys.stdout.encoding if sys.stdout is not None else "utf-8"
    sys.stdin = sys.__stdin__ = io.TextIOWrapper(io.BufferedReader(io.FileIO(0, "r", closefd=False)), encoding=enc)
    sys.stdout = sys.__stdout__ = io.TextIOWrapper(io.FileIO(1, "w", closefd=False), encoding=enc,
                                                   write_through=True)
    sys.stderr = sys.__stderr__ = io.TextIOWrapper(io.FileIO(2, "w", closefd=False), encoding=enc,
                                                   errors="backslashreplace", write_through=True)
    main_py = str(Path(__file__).resolve().parent / "__main__.py")
    sys.argv = [main_py, *args]
    if sys.path and sys.path[0] != os.path.dirname(main_py):  # -m puts the working directory first
        sys.path[0] = os.getcwd()
    if "numpy" in sys.modules:  # a fresh process's legacy global state is seeded from the OS, so here too
        sys.modules["numpy"].random.seed()
    set_title([sys.executable, "-m", "mavreact", *args])
    install()


def install() -> None:
    """``processes.spawn`` in this process forks its ``python -m mavreact`` children
    (:func:`fork_spawn`) instead of starting fresh interpreters."""
    processes.fork_hook = fork_spawn


def _run_main(args: list[str]) -> int:
    """``sys.exit(mavreact.cli.main())`` as ``python -m mavreact`` runs it; the exit status."""
    code: int = 1
    try:
        from mavreact.cli import main
        rc = main(args)
        code = 0 if rc is None else int(rc)
    except SystemExit as exc:
        if exc.code is None or isinstance(exc.code, int):
            code = exc.code or 0
        else:
            print(exc.code, file=sys.stderr)
            code = 1
    except KeyboardInterrupt:
        code = -signal.SIGINT
    except BaseException:  # noqa: BLE001 - as the interpreter: the traceback, status 1
        import traceback
        traceback.print_exc()
        code = 1
    return code


def _finish(code: int, before: set[str]) -> None:
    """The interpreter's exit: wait for threads, ``atexit``, flush; then ``_exit`` (never returns)."""
    try:
        with contextlib.suppress(Exception):
            threading._shutdown()  # type: ignore[attr-defined]  # non-daemon threads, as at exit
        with contextlib.suppress(Exception):
            atexit._run_exitfuncs()
        if os.environ.get(AUDIT_ENV) == "1":
            new = sorted(set(sys.modules) - before)
            print(f"warm: {len(new)} modules imported after the fork: {' '.join(new)}", file=sys.stderr)
        for f in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                f.flush()
    finally:
        if code < 0:  # killed by a signal (KeyboardInterrupt): die by it, as Python does
            with contextlib.suppress(OSError):
                signal.signal(-code, signal.SIG_DFL)
                os.kill(os.getpid(), -code)
        os._exit(code & 0xFF)


def fork_main(args: Sequence[str], *, log: str | Path | None = None, append: bool = True,
              env: dict[str, str] | None = None, cwd: str | Path | None = None, cpu: int | None = None) -> int:
    """Fork a child that runs ``mavreact ARGS`` (see the module doc); its pid, in the parent."""
    args = [str(a) for a in args]
    env = dict(os.environ if env is None else env)
    env[ENV] = "1"
    parent = os.getpid()
    for f in (sys.stdout, sys.stderr):  # nothing of ours buffered is written twice
        with contextlib.suppress(Exception):
            f.flush()
    pid = os.fork()
    if pid:
        return pid
    code = 127
    before = set(sys.modules)
    try:
        _become(args, None if log is None else str(log), append, env, None if cwd is None else str(cwd), cpu, parent)
        code = _run_main(args)
    except BaseException:  # noqa: BLE001 - a child must never return into its parent's code
        with contextlib.suppress(Exception):
            import traceback
            traceback.print_exc()
    _finish(code, before)
    raise AssertionError("unreachable")  # pragma: no cover


class ForkedProcess:
    """A forked child of this process, with the part of ``subprocess.Popen`` mavreact uses."""

    def __init__(self, pid: int, args: Sequence[str]) -> None:
        self.pid = pid
        self.args = list(args)
        self.returncode: int | None = None

    def _reap(self, flags: int) -> int | None:
        if self.returncode is None:
            try:
                pid, status = os.waitpid(self.pid, flags)
            except ChildProcessError:
                self.returncode = -signal.SIGKILL if self.returncode is None else self.returncode
                return self.returncode
            if pid == self.pid:
                self.returncode = os.waitstatus_to_exitcode(status)
        return self.returncode

    def poll(self) -> int | None:
        return self._reap(os.WNOHANG)

    def wait(self, timeout: float | None = None) -> int:
        if timeout is None:
            return self._reap(0)  # type: ignore[return-value]
        deadline = time.monotonic() + timeout
        delay = 0.0005
        while self.poll() is None:
            left = deadline - time.monotonic()
            if left <= 0:
                raise subprocess.TimeoutExpired(self.args, timeout)
            time.sleep(min(delay, left, 0.05))
            delay *= 2
        return self.returncode  # type: ignore[return-value]

    def send_signal(self, sig: int) -> None:
        if self.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.kill(self.pid, sig)

    def terminate(self) -> None:
        self.send_signal(signal.SIGTERM)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)


def fork_spawn(argv: Sequence[str], *, log, append: bool, stdin, stdout, stderr, env, cwd,
               text: bool = False) -> ForkedProcess | None:  # noqa: ARG001 - text changes nothing without pipes
    """``processes.spawn``'s warm path: ``argv`` forked from here if it is a ``python -m mavreact``
    child with no pipes and this process has no other thread; else None (spawn it)."""
    args = mavreact_args(argv)
    devnull = subprocess.DEVNULL
    if (args is None or stdin is not devnull or (log is None and (stdout is not devnull or stderr is not devnull))
            or threading.active_count() != 1 or not hasattr(os, "fork")):
        return None
    return ForkedProcess(fork_main(args, log=log, append=append, env=env, cwd=cwd), argv)


# ---- the server ------------------------------------------------------------------------------
def preload() -> list[str]:
    """Import :data:`PRELOAD` and build the command parser (it imports every command); the
    modules that failed to import, with why."""
    import importlib
    failed = []
    for name in PRELOAD:
        try:
            importlib.import_module(name)
        except Exception as exc:  # noqa: BLE001 - a child imports it itself then, and says why
            failed.append(f"{name}: {type(exc).__name__}: {exc}")
    from mavreact.cli import build_parser
    build_parser()
    return failed


def _send(message: dict) -> None:
    data = (json.dumps(message) + "\n").encode()
    while data:
        data = data[os.write(1, data):]


def serve() -> int:
    """The server's loop (``python -m mavreact.warm``): see the module doc."""
    set_title([sys.executable, "-m", "mavreact.warm"])
    t0 = time.monotonic()
    stop: list[int] = []
    wake_r, wake_w = os.pipe()
    _RAW_FDS.update((wake_r, wake_w))
    os.set_blocking(wake_r, False)
    os.set_blocking(wake_w, False)
    signal.set_wakeup_fd(wake_w, warn_on_full_buffer=False)
    for s in (signal.SIGTERM, signal.SIGHUP, signal.SIGINT):
        signal.signal(s, lambda signum, frame: stop.append(signum))
    signal.signal(signal.SIGCHLD, lambda signum, frame: None)
    failed = preload()
    _send({"ready": os.getpid(), "preload_s": round(time.monotonic() - t0, 3), "failed": failed,
           "threads": threading.active_count()})
    children: set[int] = set()
    buf = b""
    try:
        while not stop:
            try:
                ready, _, _ = select.select([0, wake_r], [], [], 1.0)
            except InterruptedError:
                ready = []
            if wake_r in ready:
                with contextlib.suppress(BlockingIOError):
                    while os.read(wake_r, 4096):
                        pass
            if 0 in ready:
                data = os.read(0, 65536)
                if not data:  # the worker is gone
                    break
                buf += data
                while b"\n" in buf:
                    line, buf = buf.split(b"\n", 1)
                    _serve_request(line, children, wake_r, wake_w)
            _reap(children)
    finally:
        _stop_children(children)
    return 0


def _serve_request(line: bytes, children: set[int], *own_fds: int) -> None:
    try:
        req = json.loads(line)
        pid = fork_main(req["args"], log=req.get("log"), append=req.get("append", True), env=req.get("env"),
                        cwd=req.get("cwd"), cpu=req.get("cpu"))
    except Exception as exc:  # noqa: BLE001 - the client is told why
        _send({"error": f"{type(exc).__name__}: {exc}"})
        return
    children.add(pid)
    _send({"pid": pid})


def _reap(children: set[int]) -> None:
    while children:
        try:
            pid, status = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return
        if pid == 0:
            return
        if pid in children:
            children.discard(pid)
            _send({"exit": pid, "code": os.waitstatus_to_exitcode(status)})


def _stop_children(children: set[int]) -> None:
    """SIGTERM to every child's group, up to STOP_GRACE_S for them to exit, then SIGKILL."""
    for pid in children:
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(pid, signal.SIGTERM)
    deadline = time.monotonic() + STOP_GRACE_S
    while children and time.monotonic() < deadline:
        with contextlib.suppress(OSError):
            _reap(children)
        time.sleep(0.02)
    for pid in children:
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(pid, signal.SIGKILL)
    for pid in list(children):
        with contextlib.suppress(ChildProcessError):
            os.waitpid(pid, 0)


# ---- the client ------------------------------------------------------------------------------
class ServerGone(RuntimeError):
    """The warm server exited (its message says what it last said)."""


class ServedProcess(ForkedProcess):
    """A child of the warm server: ``Popen``'s ``pid``, ``poll``, ``wait`` through the server's
    reports; signals are sent to it directly."""

    def __init__(self, server: WarmServer, pid: int, args: Sequence[str]) -> None:
        super().__init__(pid, args)
        self.server = server

    def _done(self) -> int | None:
        if self.returncode is None and self.pid in self.server.exits:
            self.returncode = self.server.exits.pop(self.pid)
        if self.returncode is None and self.server.gone and not _alive(self.pid):
            self.returncode = -signal.SIGTERM  # the server died, and its children with it
        return self.returncode

    def poll(self) -> int | None:
        if self._done() is None:
            self.server.pump(0.0)
        return self._done()

    def wait(self, timeout: float | None = None) -> int:
        deadline = None if timeout is None else time.monotonic() + timeout
        while self._done() is None:
            left = 0.5 if deadline is None else deadline - time.monotonic()
            if left <= 0:
                raise subprocess.TimeoutExpired(self.args, timeout)  # type: ignore[arg-type]
            if self.server.gone:
                time.sleep(min(0.05, left))
            else:
                self.server.pump(min(left, 0.5))
        return self.returncode  # type: ignore[return-value]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


class WarmServer:
    """A ``python -m mavreact.warm`` of this process (see the module doc)."""

    def __init__(self, env: dict[str, str] | None = None) -> None:
        import tempfile
        self.errors = tempfile.TemporaryFile()
        env = dict(os.environ if env is None else env, PYTHONUNBUFFERED="1")
        env.pop(ENV, None)
        # no PR_SET_PDEATHSIG: a worker's task thread may end before the worker; the server ends
        # when its stdin closes, which is when this process ends, however it ends
        self.proc = subprocess.Popen([sys.executable, "-m", "mavreact.warm", "." * TITLE_ROOM], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=self.errors, env=env, start_new_session=True,
                                     bufsize=0)
        self.exits: dict[int, int] = {}
        self.gone = False
        self._buf = b""
        self._replies: list[dict] = []
        self.lock = threading.RLock()
        ready = self._reply(READY_TIMEOUT_S, "ready")
        self.pid = self.proc.pid
        self.preload_s = ready.get("preload_s")
        self.failed = ready.get("failed") or []

    def alive(self) -> bool:
        return not self.gone and self.proc.poll() is None

    def why(self) -> str:
        try:
            self.errors.seek(0)
            lines = self.errors.read().decode(errors="replace").strip().splitlines()
        except OSError:
            lines = []
        return lines[-1] if lines else f"exit code {self.proc.poll()}"

    def pump(self, timeout_s: float) -> None:
        """Read what the server has said within ``timeout_s``: exits recorded, replies queued."""
        with self.lock:
            if self.gone:
                return
            fd = self.proc.stdout.fileno()  # type: ignore[union-attr]
            ready, _, _ = select.select([fd], [], [], max(0.0, timeout_s))
            if not ready:
                return
            data = os.read(fd, 65536)
            if not data:
                self.gone = True
                self.proc.wait()
                return
            self._buf += data
            while b"\n" in self._buf:
                line, self._buf = self._buf.split(b"\n", 1)
                msg = json.loads(line)
                if "exit" in msg:
                    self.exits[msg["exit"]] = msg["code"]
                else:
                    self._replies.append(msg)

    def _reply(self, timeout_s: float, key: str) -> dict:
        deadline = time.monotonic() + timeout_s
        while not self._replies:
            if self.gone:
                raise ServerGone(f"the warm start server exited: {self.why()}")
            left = deadline - time.monotonic()
            if left <= 0:
                self.close()
                raise ServerGone(f"the warm start server did not answer within {timeout_s:g} s")
            self.pump(min(left, 0.5))
        msg = self._replies.pop(0)
        if key not in msg:
            raise ServerGone(f"the warm start server: {msg.get('error', msg)}")
        return msg

    def spawn(self, args: Sequence[str], *, log: str | Path | None = None, append: bool = True,
              env: dict[str, str] | None = None, cwd: str | Path | None = None,
              cpu: int | None = None) -> ServedProcess:
        """``mavreact ARGS`` forked by the server (see the module doc), as ``processes.spawn``
        with ``log`` would start ``python -m mavreact ARGS``."""
        req = {"args": [str(a) for a in args], "log": None if log is None else str(log), "append": append,
               "env": dict(os.environ if env is None else env), "cwd": None if cwd is None else str(cwd), "cpu": cpu}
        with self.lock:
            if not self.alive():
                raise ServerGone(f"the warm start server exited: {self.why()}")
            try:
                self.proc.stdin.write((json.dumps(req) + "\n").encode())  # type: ignore[union-attr]
            except (BrokenPipeError, OSError):
                self.gone = True
                raise ServerGone(f"the warm start server exited: {self.why()}") from None
            pid = self._reply(30.0, "pid")["pid"]
        return ServedProcess(self, pid, [sys.executable, "-m", "mavreact", *req["args"]])

    def close(self, timeout_s: float = STOP_GRACE_S + 5) -> None:
        """Stop the server and whatever it still runs."""
        with contextlib.suppress(OSError):
            self.proc.stdin.close()  # type: ignore[union-attr]
        try:
            self.proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self.gone = True


_server: WarmServer | None = None
_server_lock = threading.Lock()


def server() -> WarmServer:
    """This process's warm server, started (or started again) when none runs."""
    global _server
    with _server_lock:
        if _server is None or not _server.alive():
            _server = WarmServer()
        return _server


if __name__ == "__main__":
    from mavreact.warm import serve as _serve  # the module, not __main__: one copy of its state
    sys.exit(_serve())
