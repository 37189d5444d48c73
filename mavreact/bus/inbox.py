"""A bounded queue that zenoh callbacks fill and a select() loop empties.

Zenoh's rule: a callback must not block nor call zenoh. :meth:`Inbox.put` only appends to a
``deque`` and writes one byte, non-blocking, to a wake-up pipe, so a process's ``select()``
loop can wait on :meth:`Inbox.fileno` next to its sockets and then :meth:`drain` the items.
"""
from __future__ import annotations

import collections
import os
import select
import threading
from typing import Generic, TypeVar

T = TypeVar("T")


class Inbox(Generic[T]):
    """Thread-safe FIFO with a wake-up file descriptor; oldest items dropped when full.

    :param capacity: items kept at most; beyond it the oldest are dropped and counted in
        :attr:`dropped`.
    """

    def __init__(self, capacity: int = 4096) -> None:
        if capacity < 1:
            raise ValueError(f"inbox capacity {capacity} must be >= 1")
        self._items: collections.deque[T] = collections.deque()
        self._capacity = capacity
        self.dropped = 0
        self._rfd, self._wfd = os.pipe()
        os.set_blocking(self._rfd, False)
        os.set_blocking(self._wfd, False)
        self._closed = False
        self._lock = threading.Lock()  # orders put() against close(): no write to a reused fd

    def put(self, item: T) -> None:
        """Queue ``item`` (safe from any thread, never blocks)."""
        with self._lock:
            if self._closed:
                return
            if len(self._items) >= self._capacity:
                try:
                    self._items.popleft()
                    self.dropped += 1
                except IndexError:
                    pass
            self._items.append(item)
            try:
                os.write(self._wfd, b"\0")
            except OSError:
                pass  # pipe full: a wake-up is already pending

    def put_many(self, items) -> None:
        """Queue each of ``items`` in order, with one wake-up (safe from any thread, never blocks)."""
        with self._lock:
            if self._closed:
                return
            queue = self._items
            for item in items:
                if len(queue) >= self._capacity:
                    queue.popleft()
                    self.dropped += 1
                queue.append(item)
            try:
                os.write(self._wfd, b"\0")
            except OSError:
                pass  # pipe full: a wake-up is already pending

    def pop(self) -> T | None:
        """The oldest item, or ``None`` if empty."""
        try:
            return self._items.popleft()
        except IndexError:
            return None

    def drain(self) -> list[T]:
        """Every queued item, oldest first; clears the wake-up pipe."""
        self._clear_wakeups()
        out: list[T] = []
        while True:
            try:
                out.append(self._items.popleft())
            except IndexError:
                return out

    def wait(self, timeout_s: float | None) -> bool:
        """Block until an item is queued or ``timeout_s`` passes; True if items are waiting."""
        if self._items:
            return True
        if self._closed:
            return False
        try:
            select.select([self._rfd], [], [], timeout_s)
        except (OSError, ValueError):
            return bool(self._items)
        self._clear_wakeups()
        return bool(self._items)

    def fileno(self) -> int:
        """A descriptor that is readable while items may be waiting (for ``select()``)."""
        return self._rfd

    def __len__(self) -> int:
        return len(self._items)

    def _clear_wakeups(self) -> None:
        if self._closed:
            return
        try:
            while os.read(self._rfd, 4096):
                pass
        except (BlockingIOError, OSError):
            pass

    def close(self) -> None:
        """Close the pipe; later :meth:`put` calls are ignored. Idempotent."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
        for fd in (self._wfd, self._rfd):
            try:
                os.close(fd)
            except OSError:
                pass
