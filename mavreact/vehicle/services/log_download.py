"""The log download protocol at the vehicle, as PX4's ``mavlink_log_handler``:

- ``LOG_REQUEST_LIST`` (id range) -> one ``LOG_ENTRY`` per log in the range (id, num_logs,
  last_log_num, time_utc, size); with no logs a single ``LOG_ENTRY`` with ``num_logs`` 0 (MAVSDK
  reports NO_LOGFILES instead of waiting).
- ``LOG_REQUEST_DATA`` (id, ofs, count) -> ``LOG_DATA`` packets of 90 bytes from ``ofs`` until
  ``ofs + count`` or the end of the log (a request at or past the end: one ``LOG_DATA`` with
  count 0). Sent paced from the timers (``RATE_PKT_S``) so that a UDP receiver keeps up; a new
  request replaces the one in progress, as PX4's does.
- ``LOG_ERASE`` deletes every log but the one being written; ``LOG_REQUEST_END`` stops a transfer.
"""
from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink

from mavreact.vehicle.services.log_store import erase_logs, list_logs

DATA_LEN = 90
RATE_PKT_S = 8000.0  # LOG_DATA packets per wall second (~720 kB/s)
MAX_BURST = 120      # at most this many packets in one timer tick


class LogService:
    def __init__(self, ctx, log_dir, logger=None, clock=None) -> None:
        import time
        self.ctx = ctx
        self.log_dir = log_dir
        self.logger = logger
        self.clock = clock or time.monotonic
        self._transfer = None  # [link, id, file, ofs, end, the request (its sender gets the data: ``send(to=)``)]
        self._credit = 0.0
        self._last = None
        self.messages = {"LOG_REQUEST_LIST": self.request_list, "LOG_REQUEST_DATA": self.request_data,
                         "LOG_ERASE": self.erase, "LOG_REQUEST_END": self.request_end}  # declared to the registry

    def _for_me(self, msg) -> bool:
        return msg.target_system in (0, self.ctx.sysid) and msg.target_component in (0, 1)

    def logs(self):
        if self.logger is not None:
            self.logger.flush()  # the log being written: its size so far, all of it on disk
        return list_logs(self.log_dir)

    def request_list(self, ctx, inbound) -> None:
        msg, link = inbound.msg, inbound.link
        if not self._for_me(msg):
            return
        logs = self.logs()
        n = len(logs)
        if n == 0:
            self.ctx.send(mavlink.MAVLink_log_entry_message(0, 0, 0, 0, 0), link)
            return
        lo, hi = max(0, msg.start), min(n - 1, msg.end)
        for log in logs[lo:hi + 1]:
            self.ctx.send(mavlink.MAVLink_log_entry_message(log.id, n, n - 1, log.time_utc_s, log.size), link)

    def request_data(self, ctx, inbound) -> None:
        msg, link = inbound.msg, inbound.link
        if not self._for_me(msg):
            return
        self._stop()
        logs = self.logs()
        if msg.id >= len(logs):
            self.ctx.send(mavlink.MAVLink_log_data_message(msg.id, msg.ofs, 0, bytes(DATA_LEN)), link)
            return
        log = logs[msg.id]
        end = min(log.size, msg.ofs + msg.count)
        if msg.ofs >= end:
            self.ctx.send(mavlink.MAVLink_log_data_message(msg.id, msg.ofs, 0, bytes(DATA_LEN)), link)
            return
        try:
            f = open(log.path, "rb")
        except OSError:
            self.ctx.send(mavlink.MAVLink_log_data_message(msg.id, msg.ofs, 0, bytes(DATA_LEN)), link)
            return
        f.seek(msg.ofs)
        self._transfer = [link, msg.id, f, msg.ofs, end, inbound]
        self._credit = float(MAX_BURST)
        self._last = self.clock()
        self._send_some()

    def erase(self, ctx, inbound) -> None:
        msg = inbound.msg
        if not self._for_me(msg):
            return
        self._stop()
        keep = self.logger.active_path if self.logger is not None else None
        erase_logs(self.log_dir, keep)

    def request_end(self, ctx, inbound) -> None:
        msg = inbound.msg
        if self._for_me(msg):
            self._stop()

    def _stop(self) -> None:
        if self._transfer is not None:
            self._transfer[2].close()
            self._transfer = None

    def tick(self, now: float) -> None:
        if self._transfer is None:
            return
        self._credit = min(float(MAX_BURST), self._credit + (now - self._last) * RATE_PKT_S)
        self._last = now
        self._send_some()

    def _send_some(self) -> None:
        t = self._transfer
        link, log_id, f, ofs, end, to = t
        while self._credit >= 1.0 and ofs < end:
            data = f.read(min(DATA_LEN, end - ofs))
            if not data:
                break
            self.ctx.send(mavlink.MAVLink_log_data_message(log_id, ofs, len(data), data.ljust(DATA_LEN, b"\0")), link,
                          to=to)
            ofs += len(data)
            self._credit -= 1.0
        t[3] = ofs
        if ofs >= end:
            self._stop()

    def close(self) -> None:
        self._stop()
