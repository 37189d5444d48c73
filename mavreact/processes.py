"""Child processes: the one way mavreact starts and stops them (``up``, ``fly``, the zenoh
router, every bench).

- :func:`spawn` starts a child in its own session (process group), so that a signal to the
  group reaches the child's own children too, with ``PYTHONUNBUFFERED=1`` (a log shows each line
  as it is written) and, on Linux, ``PR_SET_PDEATHSIG``: the child gets SIGTERM when the thread
  that started it dies, even by SIGKILL, so no child outlives the command that started it.
  Start children from the main thread (a worker thread's exit would stop them).
- In a warm-started process (a campaign's run: ``mavreact.warm`` sets :data:`fork_hook`), a
  ``python -m mavreact`` child with its output to a log or nowhere is forked from this process
  (which has imported what it needs) instead of started afresh, made the same in every respect
  above (``warm.fork_spawn``), when this process has no other thread.
- :func:`stop_groups` stops children: SIGTERM to every group, up to ``grace_s`` in all for them
  to exit, then SIGKILL to each group (whatever a child left behind) and reap.
- :func:`wait_for_line` waits until a child has written a line to its log (its "ready" line).
- :class:`Children` is both in a ``with`` block: whatever way the block is left (its end, an
  exception, Ctrl-C), every child started through it is stopped.
"""
from __future__ import annotations

import os
import signal
import subprocess
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

STOP_GRACE_S = 5.0
# set by ``mavreact.warm.install()`` in a warm-started process: spawn(argv, ...) asks it first, and
# it forks ``python -m mavreact`` children from this process (None: it does not apply)
fork_hook: Callable[..., object] | None = None


def die_with_parent() -> None:
    """In the child before exec: SIGTERM it when its parent dies (Linux ``PR_SET_PDEATHSIG``)."""
    try:
        import ctypes
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # 1 = PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def spawn(argv: Sequence[str], *, log: str | Path | None = None, append: bool = True, stdin=subprocess.DEVNULL,
          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env: dict[str, str] | None = None,
          cwd: str | Path | None = None, text: bool = False, bufsize: int = -1) -> subprocess.Popen:
    """Start ``argv`` in its own session, stopped with its parent (see the module doc).

    ``log``: stdout and stderr go to this file (appended, or truncated with ``append=False``);
    without it they go where ``stdout`` / ``stderr`` say (default: nowhere). ``env`` is the
    whole environment (default this process's), with ``PYTHONUNBUFFERED=1`` added.
    """
    env = dict(os.environ if env is None else env, PYTHONUNBUFFERED="1")
    if fork_hook is not None:
        forked = fork_hook(argv, log=log, append=append, stdin=stdin, stdout=stdout, stderr=stderr, env=env, cwd=cwd)
        if forked is not None:
            return forked  # type: ignore[no-any-return]  # Popen's pid, poll, wait, send_signal
    if log is None:
        return subprocess.Popen(list(argv), stdin=stdin, stdout=stdout, stderr=stderr, env=env, cwd=cwd, text=text,
                                bufsize=bufsize, start_new_session=True, preexec_fn=die_with_parent)
    with open(log, "ab" if append else "wb") as out:
        return subprocess.Popen(list(argv), stdin=stdin, stdout=out, stderr=subprocess.STDOUT, env=env, cwd=cwd,
                                text=text, bufsize=bufsize, start_new_session=True, preexec_fn=die_with_parent)


def stop_groups(procs: Iterable[subprocess.Popen | None], grace_s: float = STOP_GRACE_S) -> None:
    """SIGTERM every child's process group, wait up to ``grace_s`` in all, then SIGKILL each
    group (a child's own children must not outlive it) and reap. ``None`` entries are skipped."""
    procs = [p for p in procs if p is not None]
    for p in procs:
        if p.poll() is None:
            try:
                os.killpg(p.pid, signal.SIGTERM)
            except (ProcessLookupError, PermissionError):
                pass
    deadline = time.monotonic() + grace_s
    for p in procs:
        try:
            p.wait(timeout=max(0.05, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            pass
    for p in procs:
        try:
            os.killpg(p.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        p.wait()


def wait_for_line(proc: subprocess.Popen, log: str | Path, text: str, timeout_s: float = 60.0) -> None:
    """Wait until ``text`` appears in ``proc``'s log file ``log``.

    :raises OperationFailed: the child exited first or stayed silent for ``timeout_s`` (the
        message names the log and its last line).
    """
    from mavreact.errors import OperationFailed

    log = Path(log)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if text in _read(log):
            return
        if proc.poll() is not None:
            break
        time.sleep(0.05)
    tail = _read(log).strip().splitlines()[-1:] or ["(no output)"]
    state = f"exited with code {proc.returncode}" if proc.poll() is not None else f"silent for {timeout_s:g} s"
    raise OperationFailed(f"{log.stem} did not print {text!r} ({state}): {tail[0]} (log {log})")


def _read(path: Path) -> str:
    try:
        return path.read_text(errors="replace")
    except OSError:
        return ""


class Children:
    """The children of one command: started with :meth:`spawn`, all stopped when the ``with``
    block is left, however it is left (or by :meth:`stop`, idempotent)."""

    def __init__(self, grace_s: float = STOP_GRACE_S) -> None:
        self.grace_s = grace_s
        self.procs: list[subprocess.Popen] = []

    def spawn(self, argv: Sequence[str], **options) -> subprocess.Popen:
        """:func:`spawn` ``argv`` (same options) and keep it to stop."""
        proc = spawn(argv, **options)
        self.procs.append(proc)
        return proc

    def stop(self) -> None:
        procs, self.procs = self.procs, []
        stop_groups(procs, self.grace_s)

    def __enter__(self) -> Children:
        return self

    def __exit__(self, *_exc) -> None:
        self.stop()
