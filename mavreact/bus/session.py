"""Open zenoh sessions the way every mavreact process does.

- ``mode`` is ``client`` (every vehicle and ground tool) or ``router`` (``mavreact router``).
- Endpoints come from the command line (``--zenoh tcp/host:7447``) and/or a zenoh JSON5 config
  file (TLS, user/password, access control: see ``mavreact/bus/security.md``). Endpoints
  given explicitly replace the file's; with neither, a client connects to
  ``tcp/127.0.0.1:7447``.
- Multicast scouting is off unless the config file turns it on explicitly.
- Zenoh's rules: open a session only after any ``fork`` (never fork with a session open),
  always close it (:func:`bus_session` is a context manager that does).

Errors a user can fix (bad endpoint, unreadable config, no router there) are raised as
:class:`mavreact.errors.UserError` with one line of text.
"""
from __future__ import annotations

import argparse
import contextlib
import enum
import json
import re
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from mavreact.errors import UserError
from mavreact.protocol.stream_rates import PROFILES

from .keys import DEFAULT_ENDPOINT, DEFAULT_FLEET, check_fleet

if TYPE_CHECKING:  # pragma: no cover
    import zenoh


class Mode(enum.Enum):
    """The zenoh node mode of a process."""

    CLIENT = "client"
    ROUTER = "router"
    PEER = "peer"


_RUST_LOCATION = re.compile(r"\s+at\s+\S+\.rs:\d+\.?")


_SERDE_MESSAGE = re.compile(r'msg: "(.*?)", location')
_ENDPOINT = re.compile(r"^[a-z][a-z0-9-]*/\S+$")


def zenoh_error_text(exc: BaseException) -> str:
    """One line from a zenoh error: the parser's message if any, Rust source locations
    dropped, whitespace collapsed."""
    text = _RUST_LOCATION.sub("", str(exc))
    found = _SERDE_MESSAGE.search(text)
    if found:
        text = found.group(1)
    return " ".join(text.split()) or type(exc).__name__


def check_endpoint(endpoint: str, where: str = "zenoh endpoint") -> str:
    """Return ``endpoint`` if it has zenoh's ``<protocol>/<address>`` form, else raise UserError."""
    if not isinstance(endpoint, str) or not _ENDPOINT.match(endpoint):
        raise UserError(f"{where} {endpoint!r} must look like tcp/HOST:PORT (or tls/HOST:PORT)")
    return endpoint


def build_config(mode: Mode = Mode.CLIENT, *, connect: Sequence[str] = (), listen: Sequence[str] = (),
                 config_file: str | Path | None = None) -> zenoh.Config:
    """A ``zenoh.Config`` for ``mode``, from ``config_file`` (JSON5, optional) plus endpoints.

    :param mode: node mode; it always overrides the file's ``mode``.
    :param connect: endpoints such as ``tcp/127.0.0.1:7447`` to connect to; replace the file's if given.
    :param listen: endpoints to listen on; replace the file's if given.
    :param config_file: path of a zenoh JSON5 (or YAML) configuration file.
    :raises UserError: unreadable or invalid file, malformed endpoint.
    """
    import zenoh

    if config_file is not None:
        from mavreact import input_file
        path = Path(config_file)
        if not path.exists():
            raise UserError(f"zenoh config {path}: no such file")
        input_file.read_bytes(path, "zenoh config", f"zenoh config {path}")  # a regular file of a sane size
        try:
            config = zenoh.Config.from_file(str(path))
        except zenoh.ZError as exc:
            raise UserError(f"zenoh config {path}: {zenoh_error_text(exc)}") from None
    else:
        config = zenoh.Config()

    def insert(key: str, value, what: str) -> None:
        try:
            config.insert_json5(key, json.dumps(value))
        except zenoh.ZError as exc:
            raise UserError(f"zenoh {what} {value!r}: {zenoh_error_text(exc)}") from None

    insert("mode", mode.value, "mode")
    if connect:
        insert("connect/endpoints", [check_endpoint(e) for e in connect], "connect endpoints")
    elif mode is Mode.CLIENT and not _file_value(config, "connect/endpoints"):
        insert("connect/endpoints", [DEFAULT_ENDPOINT], "connect endpoints")
    if listen:
        insert("listen/endpoints", [check_endpoint(e) for e in listen], "listen endpoints")
    elif mode is Mode.ROUTER and _is_default(config, "listen/endpoints"):
        insert("listen/endpoints", [DEFAULT_ENDPOINT], "listen endpoints")
    if _file_value(config, "scouting/multicast/enabled") is None:
        insert("scouting/multicast/enabled", False, "scouting setting")
    return config


def _is_default(config: zenoh.Config, key: str) -> bool:
    import zenoh

    return _file_value(config, key) == _file_value(zenoh.Config(), key)


def listen_endpoints(config: zenoh.Config) -> list[str]:
    """The endpoints a router built by :func:`build_config` listens on (for its ready line)."""
    value = _file_value(config, "listen/endpoints")
    if isinstance(value, dict):
        value = value.get("router", [])
    return [str(v) for v in value or []]


def _file_value(config: zenoh.Config, key: str):
    try:
        return json.loads(config.get_json(key))
    except Exception:  # noqa: BLE001 - an unknown key just means "not set"
        return None


def open_session(mode: Mode = Mode.CLIENT, *, connect: Sequence[str] = (), listen: Sequence[str] = (),
                 config_file: str | Path | None = None) -> zenoh.Session:
    """Open a zenoh session (see :func:`build_config` for the parameters). The caller closes it.

    :raises UserError: bad configuration, or (client) no router reachable at the endpoints.
    """
    import zenoh

    config = build_config(mode, connect=connect, listen=listen, config_file=config_file)
    try:
        return zenoh.open(config)
    except zenoh.ZError as exc:
        where = ", ".join(connect or listen) or (str(config_file) if config_file else DEFAULT_ENDPOINT)
        verb = "cannot listen on" if mode is Mode.ROUTER else "cannot reach a zenoh router at"
        raise UserError(f"{verb} {where}: {zenoh_error_text(exc)}") from None


@contextlib.contextmanager
def bus_session(mode: Mode = Mode.CLIENT, *, connect: Sequence[str] = (), listen: Sequence[str] = (),
                config_file: str | Path | None = None) -> Iterator[zenoh.Session]:
    """Context manager around :func:`open_session` that always closes the session."""
    session = open_session(mode, connect=connect, listen=listen, config_file=config_file)
    try:
        yield session
    finally:
        close_quietly(session)


def close_quietly(session: zenoh.Session | None) -> None:
    """Close ``session`` if it is open; never raises (used in ``finally`` blocks)."""
    if session is None:
        return
    try:
        if not session.is_closed():
            session.close()
    except Exception:  # noqa: BLE001 - closing must not mask the original error
        pass


def undeclare_quietly(*entities) -> None:
    """Undeclare each zenoh entity given (publishers, subscribers, liveliness tokens; None is
    skipped); never raises: the session may already be closed."""
    for entity in entities:
        if entity is not None:
            try:
                entity.undeclare()
            except Exception:  # noqa: BLE001 - the session may already be closed
                pass


# --- command-line helpers shared by every tool that can use the bus ---------------------------

def add_bus_arguments(parser: argparse.ArgumentParser, *, required: bool = False) -> None:
    """Add ``--zenoh [ENDPOINT]``, ``--zenoh-config FILE`` and ``--fleet NAME`` to ``parser``.

    ``--zenoh`` alone means the local router ``tcp/127.0.0.1:7447``; absent (and no
    ``--zenoh-config``) means "do not use the bus" unless ``required``.
    """
    parser.add_argument("--zenoh", nargs="?", const=DEFAULT_ENDPOINT, default=None, metavar="ENDPOINT",
                        required=required,
                        help=f"work over the zenoh bus through the router at ENDPOINT (default {DEFAULT_ENDPOINT})")
    parser.add_argument("--zenoh-config", default=None, metavar="FILE",
                        help="zenoh JSON5 config file (TLS, user/password, access control)")
    parser.add_argument("--fleet", default=DEFAULT_FLEET, metavar="NAME",
                        help=f"fleet name, the first key chunk (default {DEFAULT_FLEET})")


BUS_PROFILES = tuple(PROFILES)  # the stream profiles (mavreact.protocol.stream_rates)


def add_bus_profile_argument(parser: argparse.ArgumentParser) -> None:
    """``--bus-profile fleet|normal``: the stream rates of a vehicle's bus link."""
    parser.add_argument("--bus-profile", choices=BUS_PROFILES, default="fleet",
                        help="telemetry the vehicle streams on the bus: 'fleet' (default) what the fleet dashboard "
                             "draws, a few messages at 0.5-2 Hz (about 20 frames/s), as PX4's minimal mode; 'normal' "
                             "the GCS link's full set (about 290 frames/s). Either way a ground tool on the bus gets "
                             "any stream at the rate it asks for (SET_MESSAGE_INTERVAL)")


def bus_requested(args: argparse.Namespace) -> bool:
    """True if the parsed arguments ask for the bus (``--zenoh`` or ``--zenoh-config``)."""
    return bool(getattr(args, "zenoh", None) or getattr(args, "zenoh_config", None))


def session_from_args(args: argparse.Namespace) -> zenoh.Session:
    """Open a client session from arguments added by :func:`add_bus_arguments`."""
    try:
        check_fleet(getattr(args, "fleet", DEFAULT_FLEET))
    except ValueError as exc:
        raise UserError(f"--fleet: {exc}") from None
    connect = [args.zenoh] if getattr(args, "zenoh", None) else []
    return open_session(Mode.CLIENT, connect=connect, config_file=getattr(args, "zenoh_config", None))
