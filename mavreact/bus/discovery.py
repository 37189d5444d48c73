"""Fleet discovery through zenoh liveliness: which vehicles run, and when they come and go.

Every vehicle holds the token ``<fleet>/@live/<sysid>`` while it runs; zenoh drops it when
the vehicle closes its session or its process dies (the router notices the lost transport).

- :func:`list_vehicles` asks once: the sysids alive now (or :class:`DiscoveryIncomplete`
  when the routers did not finish answering).
- :class:`FleetWatcher` follows the changes: :meth:`FleetWatcher.poll` returns the
  :class:`VehicleEvent` s since the last call (vehicles already alive are reported first).
"""
from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

from .inbox import Inbox
from .keys import DEFAULT_FLEET, check_fleet, live_selector, parse_live_key

if TYPE_CHECKING:  # pragma: no cover
    import zenoh


class VehicleEvent(NamedTuple):
    """A vehicle appeared (``alive=True``) or disappeared (``alive=False``)."""

    sysid: int
    alive: bool


class DiscoveryIncomplete(TimeoutError):
    """The routers did not finish answering a liveliness query: the sysids heard are not all.

    ``partial`` holds the ones that were heard before the query ended.
    """

    def __init__(self, reason: str, partial: list[int]) -> None:
        super().__init__(f"the routers did not answer the vehicle list ({reason})")
        self.partial = partial


def list_vehicles(session: zenoh.Session, fleet: str = DEFAULT_FLEET, timeout_s: float = 1.0) -> list[int]:
    """Sorted sysids of the vehicles of ``fleet`` whose liveliness token exists now.

    :param timeout_s: how long to wait for the answers of the routers, seconds (a complete
        answer returns at once, in a few milliseconds on loopback).
    :raises DiscoveryIncomplete: the query ended on an error reply (zenoh's ``Timeout`` when
        a router was too slow), so the list may miss vehicles. An empty or short list taken
        for the truth would make a ground tool pick the wrong vehicle or none.
    """
    found: set[int] = set()
    error: str | None = None
    for reply in session.liveliness().get(live_selector(check_fleet(fleet)), timeout=timeout_s):
        sample = reply.ok
        if sample is None:
            error = reply.err.payload.to_string() if reply.err is not None else "an error reply"
            continue
        try:
            found.add(parse_live_key(str(sample.key_expr))[1])
        except ValueError:
            continue
    if error is not None:
        raise DiscoveryIncomplete(error, sorted(found))
    return sorted(found)


class FleetWatcher:
    """Follows the liveliness tokens of ``fleet`` over ``session`` (which the caller owns).

    The zenoh callback only queues ``(key, kind)``; :meth:`poll` turns them into events in
    the caller's thread. ``fileno()`` is readable when events may be waiting.
    """

    def __init__(self, session: zenoh.Session, fleet: str = DEFAULT_FLEET) -> None:
        import zenoh

        self.fleet = check_fleet(fleet)
        self._alive: set[int] = set()
        self._inbox: Inbox[tuple[str, bool]] = Inbox(4096)
        inbox = self._inbox
        put_kind = zenoh.SampleKind.PUT
        self._subscriber = session.liveliness().declare_subscriber(
            live_selector(self.fleet),
            lambda sample: inbox.put((str(sample.key_expr), sample.kind == put_kind)),
            history=True)
        self._closed = False

    def poll(self) -> list[VehicleEvent]:
        """The appearances and disappearances since the last call, in order."""
        events: list[VehicleEvent] = []
        for key, alive in self._inbox.drain():
            try:
                _, sysid = parse_live_key(key)
            except ValueError:
                continue
            if alive and sysid not in self._alive:
                self._alive.add(sysid)
                events.append(VehicleEvent(sysid, True))
            elif not alive and sysid in self._alive:
                self._alive.discard(sysid)
                events.append(VehicleEvent(sysid, False))
        return events

    def vehicles(self) -> list[int]:
        """Sorted sysids alive, as of the last :meth:`poll` (call it first)."""
        return sorted(self._alive)

    def wait(self, timeout_s: float | None) -> bool:
        """Block until an event may be waiting or ``timeout_s`` passes."""
        return self._inbox.wait(timeout_s)

    def fileno(self) -> int:
        return self._inbox.fileno()

    def close(self) -> None:
        """Undeclare the liveliness subscriber. Idempotent."""
        if self._closed:
            return
        self._closed = True
        try:
            self._subscriber.undeclare()
        except Exception:  # noqa: BLE001 - session may already be closed
            pass
        self._inbox.close()

    def __enter__(self) -> FleetWatcher:
        return self

    def __exit__(self, *_exc) -> None:
        self.close()
