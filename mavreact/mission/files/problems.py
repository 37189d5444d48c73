"""Every problem of a mission file, collected at once.

A reader does not stop at the first bad value: it records each problem with *where* it is
(``line 7`` for text files, a JSON path such as ``mission.items[3].params[4]`` for ``.plan``
files) and *what* is wrong, then raises one :class:`MissionFileError` listing them all, so a
user fixes a file in one pass. Nothing is uploaded or written from a file with any problem.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from mavreact.errors import UserError

MAX_LISTED = 50  # a file with thousands of bad lines lists the first 50 and counts the rest


@dataclass(frozen=True)
class Problem:
    """One problem: ``where`` (``line 7``, ``mission.items[2]``) and ``what`` is wrong."""

    where: str
    what: str

    def __str__(self) -> str:
        return f"{self.where}: {self.what}"


class MissionFileError(UserError):
    """A mission file with one or more problems; ``str()`` lists every one of them."""

    def __init__(self, source: str, problems: list[Problem]) -> None:
        self.source = source
        self.problems = list(problems)
        super().__init__(self._message())

    def _message(self) -> str:
        n = len(self.problems)
        head = f"{self.source}: {n} problem{'s' if n != 1 else ''}, nothing was loaded"
        lines = [head] + [f"  {p}" for p in self.problems[:MAX_LISTED]]
        if n > MAX_LISTED:
            lines.append(f"  ... and {n - MAX_LISTED} more")
        return "\n".join(lines)


@dataclass
class Problems:
    """A collector: ``add(where, what)`` while reading, ``raise_if_any()`` at the end."""

    source: str
    found: list[Problem] = field(default_factory=list)
    warned: list[Problem] = field(default_factory=list)

    def add(self, where: str, what: str) -> None:
        self.found.append(Problem(where, what))

    def warn(self, where: str, what: str) -> None:
        """Something the file is loaded with but a user should know (``mission show`` says it)."""
        self.warned.append(Problem(where, what))

    def __bool__(self) -> bool:
        return bool(self.found)

    def raise_if_any(self) -> None:
        if self.found:
            raise MissionFileError(self.source, self.found)
