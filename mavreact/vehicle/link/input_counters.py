"""Bad ground input as running totals and per-second rates (counters that keep counting).

``SYS_STATUS``'s 16-bit error fields saturated within seconds of a flood and then said
nothing. The totals now live in ``NAMED_VALUE_INT`` (``RX_BAD``: frames that did not parse or
were unusable or refused; ``RX_DROP``: datagrams dropped unparsed, over a loop turn's budget
or too long), 32-bit and never saturated in practice (2^31 frames is 30 hours of a 20k/s
flood); ``SYS_STATUS`` carries the rates over the last second (``errors_comm`` and
``errors_count1..4`` per second, ``drop_rate_comm`` the share of datagrams dropped or bad).
"""
from __future__ import annotations

import dataclasses

INT32_MAX = 2**31 - 1
WINDOW_S = 1.0
BAD_INPUT_REPORT_S = 5.0  # at most one STATUSTEXT about bad ground input per this many wall seconds


@dataclasses.dataclass(frozen=True)
class Totals:
    """Running totals of one vehicle's input (see ``Vehicle.input_totals``)."""
    rx_frames: int = 0
    rx_bad: int = 0  # ground frames that did not parse
    rx_dropped: int = 0  # ground datagrams dropped unparsed
    rejected: int = 0  # well-formed frames with unusable content
    denied: int = 0  # writes the signing rule refused
    sim_bad: int = 0  # bad sim-link frames
    unsupported: int = 0  # legal requests not supported: UNSUPPORTED answers, unknown message ids (not bad)

    @property
    def bad(self) -> int:
        return self.rx_bad + self.rejected + self.denied + self.sim_bad

    def minus(self, other: Totals) -> Totals:
        return Totals(*(a - b for a, b in zip(dataclasses.astuple(self), dataclasses.astuple(other))))

    def scaled(self, factor: float) -> Totals:
        return Totals(*(int(round(a * factor)) for a in dataclasses.astuple(self)))


class RateMeter:
    """Per-second rates of ``Totals``: the change over the last complete window of wall time."""

    def __init__(self, window_s: float = WINDOW_S) -> None:
        self.window_s = window_s
        self._start_s: float | None = None
        self._start = Totals()
        self.rate = Totals()  # per second, over the last complete window

    def update(self, now_s: float, totals: Totals) -> Totals:
        if self._start_s is None:
            self._start_s, self._start = now_s, totals
        elif now_s - self._start_s >= self.window_s:
            self.rate = totals.minus(self._start).scaled(1.0 / (now_s - self._start_s))
            self._start_s, self._start = now_s, totals
        return self.rate


class InputReport:
    """The input's per-second rates (``RateMeter``) and the bad-input STATUSTEXT: at most one per
    ``period_s`` of wall time, saying what went bad since the last one."""

    def __init__(self, period_s: float = BAD_INPUT_REPORT_S) -> None:
        self.meter = RateMeter()
        self.period_s = period_s
        self._bad = 0  # the totals the last report said
        self._dropped = 0
        self._next_s = 0.0

    @property
    def rate(self) -> Totals:
        return self.meter.rate

    def update(self, now_s: float, totals: Totals) -> str | None:
        """The rates updated; the text to say now, if any."""
        rate = self.meter.update(now_s, totals)
        total, dropped = totals.bad, totals.rx_dropped
        if not ((total > self._bad or dropped > self._dropped) and now_s >= self._next_s):
            return None
        text = f"ground input: {total - self._bad} bad or refused frames ({total} total, {rate.bad}/s)"
        if dropped > self._dropped:
            text += f", {dropped - self._dropped} datagrams dropped ({dropped} total, {rate.rx_dropped}/s)"
        self._bad, self._dropped = total, dropped
        self._next_s = now_s + self.period_s
        return text


def u16(n: int) -> int:
    return max(0, min(int(n), 65535))


def i32(n: int) -> int:
    return max(-INT32_MAX - 1, min(int(n), INT32_MAX))


def drop_share_c_pct(rate: Totals) -> int:
    """``drop_rate_comm``: the share of ground datagrams and frames, over the last second,
    that were dropped unparsed or did not parse, in c% (0..10000)."""
    lost = rate.rx_bad + rate.rx_dropped
    seen = lost + rate.rx_frames
    return int(10000 * lost / seen) if seen else 0
