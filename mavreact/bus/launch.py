"""Make sure a zenoh router serves the launchers' fleet: use one that runs, else start one.

``mavreact up`` and ``mavreact fly`` put every controller on the bus (docs/architecture.md, "Zenoh
bus"): when no router answers at the endpoint (default ``tcp/127.0.0.1:7447``) they start
``mavreact router --listen ENDPOINT`` as a child in its own process group, wait for its ready
line, and stop it when they stop; a router that already runs (another ``up``, a user's
``mavreact router``, a machine's router) is used and left alone::

    with ensure_router("tcp/127.0.0.1:7447", log_path=out / "router.log") as router:
        ...  # start controllers with ["--zenoh", router.endpoint]
    # a router this started is stopped here; one that was already there keeps running

Reachability is a TCP connect to the endpoint's address, so the launcher itself never
imports zenoh nor opens a session before it forks its children (zenoh's rule). A router is
only ever started for a loopback ``tcp/`` endpoint: anything else (another host, ``tls/``)
has to be running already.
"""
from __future__ import annotations

import ipaddress
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

from mavreact.errors import OperationFailed, UserError
from mavreact.processes import STOP_GRACE_S, spawn, stop_groups

from .keys import DEFAULT_ENDPOINT
from .router import READY_PREFIX
from .session import check_endpoint

PROBE_TIMEOUT_S = 0.5
READY_TIMEOUT_S = 20.0
LOCAL_HOSTS = ("localhost",)


def parse_tcp_endpoint(endpoint: str) -> tuple[str, int] | None:
    """``'tcp/127.0.0.1:7447'`` -> ``('127.0.0.1', 7447)``; ``None`` for other protocols.

    :raises UserError: a malformed endpoint, or a ``tcp/`` one without a valid port.
    """
    check_endpoint(endpoint)
    proto, address = endpoint.split("/", 1)
    if proto != "tcp":
        return None
    address = address.split("#", 1)[0].split("?", 1)[0]  # zenoh endpoint metadata / config
    host, sep, port_text = address.rpartition(":")
    host = host.strip("[]")
    if not sep or not host or not port_text.isdigit() or not 0 < int(port_text) < 65536:
        raise UserError(f"zenoh endpoint {endpoint!r}: expected tcp/HOST:PORT with PORT in 1..65535")
    return host, int(port_text)


def is_loopback(host: str) -> bool:
    """True for ``localhost`` and loopback addresses (``127.x.y.z``, ``::1``)."""
    if host in LOCAL_HOSTS:
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def router_reachable(endpoint: str, timeout_s: float = PROBE_TIMEOUT_S) -> bool:
    """True if something accepts TCP connections at ``endpoint``'s address (``tcp/`` only;
    other protocols are assumed reachable: the clients will say if they are not)."""
    address = parse_tcp_endpoint(endpoint)
    if address is None:
        return True
    try:
        with socket.create_connection(address, timeout=timeout_s):
            return True
    except OSError:
        return False


class RouterHandle:
    """The router a launcher's fleet uses: started here (``started``) or found running.

    :attr endpoint: what the fleet's processes pass to ``--zenoh``.
    :attr proc: the router process this started, else ``None``.
    :attr log_path: where its output goes (``None`` if not started here).
    """

    def __init__(self, endpoint: str, proc: subprocess.Popen | None = None, log_path: Path | None = None) -> None:
        self.endpoint = endpoint
        self.proc = proc
        self.log_path = log_path

    @property
    def started(self) -> bool:
        """True if this handle started the router (and :meth:`stop` will stop it)."""
        return self.proc is not None

    def alive(self) -> bool:
        """True while a router this started runs (always True for a found one)."""
        return self.proc is None or self.proc.poll() is None

    def stop(self, grace_s: float = STOP_GRACE_S) -> None:
        """Stop a router this started (SIGTERM to its process group, SIGKILL after ``grace_s``);
        a router found running is left alone. Idempotent."""
        proc, self.proc = self.proc, None
        if proc is None:
            return
        stop_groups([proc], grace_s)

    def __enter__(self) -> RouterHandle:
        return self

    def __exit__(self, *_exc) -> None:
        self.stop()

    def __repr__(self) -> str:
        how = f"started, pid {self.proc.pid}" if self.proc is not None else "already running"
        return f"RouterHandle({self.endpoint!r}, {how})"


def router_argv(endpoint: str, config_file: str | Path | None = None) -> list[str]:
    """The command line of ``mavreact router`` listening on ``endpoint`` (this interpreter)."""
    argv = [sys.executable, "-m", "mavreact", "router", "--listen", endpoint]
    if config_file is not None:
        argv += ["--config", str(Path(config_file).resolve())]
    return argv


def need_router(endpoint: str = DEFAULT_ENDPOINT) -> bool:
    """True if a router has to be started for ``endpoint``: nothing answers there and it is a
    loopback ``tcp/`` endpoint.

    :raises UserError: nothing answers at a non-loopback endpoint (it is not ours to start).
    """
    address = parse_tcp_endpoint(endpoint)
    if address is None or router_reachable(endpoint):
        return False
    if not is_loopback(address[0]):
        raise UserError(f"no zenoh router answers at {endpoint} and it is not on this machine: start one "
                        "there (mavreact router --listen ...) or point --zenoh at a running one")
    return True


def wait_ready(proc: subprocess.Popen, log_path: Path, endpoint: str, timeout_s: float = READY_TIMEOUT_S) -> None:
    """Wait until the router at ``proc`` printed its ready line and accepts connections.

    :raises OperationFailed: it exited or stayed silent (with the last line of its log).
    """
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if READY_PREFIX in _read(log_path) and router_reachable(endpoint):
            return
        if proc.poll() is not None:
            break
        time.sleep(0.05)
    lines = _read(log_path).strip().splitlines()
    why = lines[-1] if lines else "no output"
    state = f"exited with code {proc.returncode}" if proc.poll() is not None else f"not ready in {timeout_s:g} s"
    raise OperationFailed(f"zenoh router on {endpoint} {state}: {why} (log {log_path})")


def _read(path: Path) -> str:
    try:
        return Path(path).read_text(errors="replace")
    except OSError:
        return ""


def start_router(endpoint: str, log_path: str | Path, config_file: str | Path | None = None,
                 timeout_s: float = READY_TIMEOUT_S) -> RouterHandle:
    """Start ``mavreact router --listen endpoint`` (own process group, output to ``log_path``)
    and wait until it is ready. The caller stops it (:meth:`RouterHandle.stop`)."""
    log_path = Path(log_path)
    log_path.parent.mkdir(parents=True, exist_ok=True)
    proc = spawn(router_argv(endpoint, config_file), log=log_path)
    handle = RouterHandle(endpoint, proc, log_path)
    try:
        wait_ready(proc, log_path, endpoint, timeout_s)
    except BaseException:
        handle.stop()
        raise
    return handle


def ensure_router(endpoint: str = DEFAULT_ENDPOINT, *, log_path: str | Path | None = None,
                  config_file: str | Path | None = None, timeout_s: float = READY_TIMEOUT_S) -> RouterHandle:
    """The router for ``endpoint``: the one that answers there, or a new ``mavreact router``
    (output to ``log_path``, default a temporary file) when none does and the endpoint is local.

    Always returns a handle; :meth:`RouterHandle.stop` (or ``with``) stops only a router
    started here.

    :param endpoint: ``tcp/HOST:PORT`` (or another zenoh endpoint, then assumed running).
    :param config_file: zenoh JSON5 config for a router started here (TLS, ACL ...).
    :raises UserError: a malformed endpoint, or no router at a non-local one.
    :raises OperationFailed: the router started here did not become ready.
    """
    if not need_router(endpoint):
        return RouterHandle(endpoint)
    if log_path is None:
        import tempfile
        log_path = Path(tempfile.mkdtemp(prefix="mavreact-router-")) / "router.log"
    return start_router(endpoint, log_path, config_file, timeout_s)


def bus_arguments(args) -> list[str]:
    """The bus options every controller ``up`` and ``fly`` start gets, from their own
    ``--zenoh`` / ``--zenoh-config`` / ``--fleet`` / ``--no-bus`` (``[]`` with ``--no-bus``)."""
    from .keys import DEFAULT_FLEET, check_fleet
    given = bool(getattr(args, "zenoh", None) or getattr(args, "zenoh_config", None))
    if getattr(args, "no_bus", False):
        if given:
            raise UserError("--no-bus and --zenoh/--zenoh-config contradict each other: give one")
        return []
    try:
        check_fleet(args.fleet)
    except ValueError as exc:
        raise UserError(f"--fleet: {exc}") from None
    out = []
    if args.zenoh or not args.zenoh_config:
        out += ["--zenoh", check_endpoint(args.zenoh or DEFAULT_ENDPOINT, "--zenoh")]
    if args.zenoh_config:
        if not os.path.isfile(args.zenoh_config):
            raise UserError(f"--zenoh-config {args.zenoh_config}: no such file")
        from .session import build_config
        build_config(config_file=args.zenoh_config)  # zenoh's own reading, here: a bad file starts no child
        out += ["--zenoh-config", os.path.abspath(args.zenoh_config)]
    if args.fleet != DEFAULT_FLEET:
        out += ["--fleet", args.fleet]
    if getattr(args, "bus_profile", "fleet") != "fleet":
        out += ["--bus-profile", args.bus_profile]
    return out
