"""The dashboard's screens as pure functions of a telemetry snapshot.

Every view is built as single lines of ``rich.text.Text`` (never wrapped, cropped to the
width) with a priority each; a view that does not fit drops the least important lines
first, so the screen always fits the terminal (80x24 and up) and never wraps.
"""
from __future__ import annotations

from collections.abc import Sequence

from pymavlink.dialects.v20 import common as mavlink
from rich.segment import Segment
from rich.text import Text

from .snapshot import SigningState, TelemetrySnapshot, VehicleSnapshot

SPARK = "▁▂▃▄▅▆▇█"
BAR_FULL, BAR_EMPTY = "█", "░"
BAR_PARTS = " ▏▎▍▌▋▊▉"
NONE = "—"
DETAIL_MIN_LINES = 9  # the selected vehicle's pane keeps at least this many lines (borders included)
MOTOR_LIMIT = 0.995  # a motor command at or above this reads as saturated

# message names shortened for the rates line
_SHORT = {
    "ATTITUDE": "ATT", "ATTITUDE_QUATERNION": "AQ", "LOCAL_POSITION_NED": "LPOS",
    "GLOBAL_POSITION_INT": "GPOS", "SERVO_OUTPUT_RAW": "SERVO", "SYS_STATUS": "SYS",
    "HEARTBEAT": "HB", "HOME_POSITION": "HOME", "EXTENDED_SYS_STATE": "EXT",
    "MISSION_CURRENT": "MCUR", "NAMED_VALUE_FLOAT": "NVF", "STATUSTEXT": "TEXT",
    "POSITION_TARGET_LOCAL_NED": "PTGT", "NAV_CONTROLLER_OUTPUT": "NAV", "GPS_RAW_INT": "GPS",
    "VFR_HUD": "HUD", "PARAM_VALUE": "PARAM", "COMMAND_ACK": "ACK", "MISSION_ITEM_REACHED": "REACHED",
    "AUTOPILOT_VERSION": "VERSION",
}
_SEVERITY_STYLE = {0: "bold red", 1: "bold red", 2: "bold red", 3: "red", 4: "yellow", 5: "cyan"}


# ---- small pure helpers ---------------------------------------------------------------
def bar(fraction: float | None, width: int) -> str:
    """A horizontal bar of ``width`` cells filled to ``fraction`` (clipped to [0, 1]), with
    eighth-cell resolution."""
    if width <= 0:
        return ""
    if fraction is None:
        return BAR_EMPTY * width
    eighths = round(min(1.0, max(0.0, fraction)) * width * 8)
    full, part = divmod(eighths, 8)
    s = BAR_FULL * full + (BAR_PARTS[part] if part and full < width else "")
    return s + BAR_EMPTY * (width - len(s))


def sparkline(samples: Sequence[tuple[float, float]], width: int, span_s: float, end_s: float | None = None,
              top: float | None = None) -> str:
    """``samples`` (t s, value >= 0) over the last ``span_s`` seconds before ``end_s`` as
    ``width`` characters, one bin each (the bin's maximum), scaled to ``top`` (default: the
    largest value). Bins with no sample are blank."""
    if width <= 0:
        return ""
    if not samples:
        return " " * width
    end = samples[-1][0] if end_s is None else end_s
    start = end - span_s
    bins: list[float | None] = [None] * width
    for t, value in samples:
        if t < start or t > end:
            continue
        i = min(width - 1, int((t - start) / span_s * width))
        if bins[i] is None or value > bins[i]:
            bins[i] = value
    peak = top if top is not None else max((b for b in bins if b is not None), default=0.0)
    out = []
    for b in bins:
        if b is None:
            out.append(" ")
        elif peak <= 0:
            out.append(SPARK[0])
        else:
            out.append(SPARK[min(len(SPARK) - 1, int(b / peak * (len(SPARK) - 1) + 0.5))])
    return "".join(out)


def _f(value: float | None, fmt: str) -> str:
    """``value`` formatted, or the none mark padded to the format's width (columns stay put)."""
    if value is None:
        width = fmt.split(".")[0].rstrip("dfegs")
        return NONE.rjust(int(width) if width.isdigit() else 0)
    return format(value, fmt)


def _duration(seconds: float | None) -> str:
    if seconds is None:
        return NONE
    if seconds < 100:
        return f"{seconds:.1f} s"
    m, s = divmod(int(seconds), 60)
    return f"{m}:{s:02d}"


def _fit(lines: list[tuple[int, Text]], max_lines: int) -> list[Text]:
    """Keep at most ``max_lines`` lines, dropping the highest priority numbers (least
    important) first and, among equals, the last ones; order is kept."""
    if len(lines) <= max_lines:
        return [t for _, t in lines]
    order = sorted(range(len(lines)), key=lambda i: (lines[i][0], i))
    keep = sorted(order[:max(0, max_lines)])
    return [lines[i][1] for i in keep]


def _line(*parts: tuple[str, str] | str) -> Text:
    text = Text(no_wrap=True, overflow="crop")
    for part in parts:
        if isinstance(part, str):
            text.append(part)
        else:
            text.append(*part)
    return text


# ---- one vehicle ----------------------------------------------------------------------
def _title(v: VehicleSnapshot) -> Text:
    t = _line((f"V{v.sysid} ", "bold"), (v.mode, "bold cyan"), "  ",
              ("ARMED", "bold red") if v.armed else ("disarmed", "green"), "  ", v.system_status, " ")
    if v.crash is not None:
        t.append_text(_line(" ", ("CRASHED", "bold white on red"), " "))
    if v.link.lost_link:
        t.append_text(_line(" ", ("LINK LOST", "bold white on red"), " "))
    return t


def vehicle_lines(v: VehicleSnapshot, width: int) -> list[tuple[int, Text]]:
    """The detail lines of one vehicle with their priority (0 = keep longest)."""
    link = v.link
    lines: list[tuple[int, Text]] = []
    rtf = "" if v.rtf is None else f"  x{v.rtf:.2f} real time"
    hb = _duration(link.heartbeat_age_s)
    link_style = "bold white on red" if link.lost_link else "green"
    link_word = "LOST" if link.lost_link else "OK"
    lines.append((0, _line(f"sim {_duration(v.sim_time_s)}{rtf}".ljust(36), "link ", (link_word, link_style),
                           f"  hb {hb}  {link.rate_hz:.0f} msg/s")))
    p = v.pos_ned_m
    pos = f"N {p[0]:+8.2f}  E {p[1]:+8.2f}  D {p[2]:+8.2f} m" if p else NONE
    lines.append((0, _line(("pos  ", "dim"), pos, f"   speed {_f(v.speed_m_s, '.2f')} m/s")))
    if v.lat_deg is not None:
        geo = (f"{abs(v.lat_deg):.7f}{'N' if v.lat_deg >= 0 else 'S'}  "
               f"{abs(v.lon_deg):.7f}{'E' if v.lon_deg >= 0 else 'W'}  {v.alt_amsl_m:.2f} m AMSL")
    else:
        geo = NONE
    lines.append((2, _line(("geo  ", "dim"), geo, f"   height {_f(v.height_m, '.2f')} m")))
    a = v.attitude_deg
    att = f"roll {a[0]:+6.1f}°  pitch {a[1]:+6.1f}°  yaw {a[2]:+7.1f}°" if a else NONE
    lines.append((1, _line(("att  ", "dim"), att)))
    bw = 16
    bound = v.rate_bound_rad_s
    frac = None if v.rate_rad_s is None or bound is None else v.rate_rad_s / bound
    style = "red" if frac is not None and frac > 1.0 else "yellow" if frac is not None and frac > 0.8 else "green"
    if bound is None:
        of = f" {v.controller_name}: no proven bound"
    else:
        of = f" {_f(None if frac is None else 100 * frac, '3.0f')}% of {'ω_B' if v.controller else 'α/kω'} {bound:.2f}"
    lines.append((1, _line(("rate ", "dim"), f"|ω| {_f(v.rate_rad_s, '5.2f')} rad/s ", (bar(frac, bw), style), of)))
    if v.controller is not None:
        from mavreact.control.controllers import describe
        lines.append((3, _line(("ctrl ", "dim"), describe(v.controller_name, v.controller_bounds())
                               if not v.controller_name.startswith("RCT_CTRL") else v.controller_name)))
    tn = v.torque_norm_nm
    tfrac = None if tn is None else tn / v.alpha_nm
    tstyle = "red" if tfrac is not None and tfrac > 1.0 else "green"
    lines.append((1, _line(("τ    ", "dim"), f"|τ| {_f(tn, '5.2f')} N m   ", (bar(tfrac, bw), tstyle),
                           f" {_f(None if tfrac is None else 100 * tfrac, '3.0f')}% of α {v.alpha_nm:.2f}"
                           f"   T {_f(v.thrust_n, '.1f')} N")))
    if v.torque_nm is not None:
        tx, ty, tz = v.torque_nm
        lines.append((3, _line(("     ", "dim"), f"τx {tx:+6.2f}  τy {ty:+6.2f}  τz {tz:+6.2f} N m")))
    lines.append((1, _motor_line(v.motors)))
    lines.append((1, _mission_line(v)))
    if v.fence_enabled:
        lines.append((2, _fence_line(v)))
    if v.estimator is not None:
        lines.append((2, _estimator_line(v)))
    spark_w = max(8, min(width, 80) - 26)
    peak = max((e for _, e in v.err_history), default=None)
    lines.append((1, _line(("err  ", "dim"), f"{_f(v.err_m, '7.3f')} m ",
                           (sparkline(v.err_history, spark_w, 60.0, v.sim_time_s), "magenta"),
                           f" max {_f(peak, '.2f')}")))
    signing_style = "green" if link.signing is SigningState.SIGNED else "yellow"
    lines.append((2, _line(("link ", "dim"), f"frames {link.frames}  lost {link.lost} ({link.loss_pct:.1f}%)  ",
                           "signing ", (link.signing.value, signing_style))))
    rates = "  ".join(f"{_SHORT.get(n, n[:6])} {r:.0f}" if r >= 9.95 else f"{_SHORT.get(n, n[:6])} {r:.1f}"
                      for n, r in link.rates_hz)
    lines.append((4, _line(("Hz   ", "dim"), rates or NONE)))
    n_text = len(v.statustext)
    for i, (severity, text) in enumerate(v.statustext):  # oldest first; the newest is kept longest
        lines.append((3 + 2 * (n_text - 1 - i), _line(("msg  ", "dim"), (text, _SEVERITY_STYLE.get(severity, "")))))
    return lines


def _motor_line(motors: tuple[float, ...] | None) -> Text:
    text = _line(("mot  ", "dim"))
    if motors is None:
        text.append(NONE)
        return text
    for i, u in enumerate(motors[:4]):
        style = "red" if u >= MOTOR_LIMIT or u <= 1 - MOTOR_LIMIT else "blue"
        text.append(f"{i + 1} ")
        text.append(bar(u, 8), style)
        text.append(f" {u:4.2f}  ")
    return text


def _estimator_line(v: VehicleSnapshot) -> Text:
    """The EKF: attitude, GPS and position state (red when the attitude or the position is lost),
    accuracy, test ratios."""
    flags, r_vel, r_posh, r_posv, r_mag, eph = v.estimator
    if flags and not flags & mavlink.ESTIMATOR_ATTITUDE:  # running, but no attitude: the IMU stopped
        state = ("NO ATTITUDE: IMU data stopped", "bold white on red")
    elif flags & mavlink.ESTIMATOR_POS_HORIZ_ABS:
        state = ("GPS ok" if v.gps_ok is not False else "GPS LOST, coasting", "green" if v.gps_ok is not False
                 else "bold black on yellow")
    elif flags & mavlink.ESTIMATOR_CONST_POS_MODE:
        state = ("no position yet", "yellow")
    else:
        state = ("NO POSITION" + (": GPS lost" if v.gps_ok is False else ""), "bold white on red")
    worst = max(r_vel, r_posh, r_posv, r_mag)
    rstyle = "red" if worst > 1.0 else "yellow" if worst > 0.5 else "green"
    return _line(("ekf  ", "dim"), state, f"   ±{eph:.1f} m   ratios vel {r_vel:.2f} pos {r_posh:.2f} "
                 f"hgt {r_posv:.2f} mag ", (f"{r_mag:.2f}", rstyle))


GF_ACTION_WORDS = {0: "none", 1: "warning", 2: "hold", 3: "return", 4: "terminate", 5: "land"}


def _fence_line(v: VehicleSnapshot) -> Text:
    """The geofence: inside or BREACH, how many breaches so far, the action GF_ACTION takes."""
    state = ("BREACH", "bold white on red") if v.fence_breached else ("inside", "green")
    count = "" if v.fence_breaches is None else f"   breaches {v.fence_breaches}"
    action = NONE if v.fence_action is None else GF_ACTION_WORDS.get(v.fence_action, str(v.fence_action))
    return _line(("fence ", "dim"), state, count, f"   action {action}")


def _mission_line(v: VehicleSnapshot) -> Text:
    if v.mission_seq is None or (v.mission_total is None and v.mission_seq == 0):
        return _line(("wp   ", "dim"), "no mission")
    total = NONE if v.mission_total is None else str(v.mission_total)
    return _line(("wp   ", "dim"), f"item {v.mission_seq} of {total}",
                 f"   next {_f(v.dist_to_next_m, '.1f')} m   in {_duration(v.time_to_next_s)}")


def boxed(title: Text | str, lines: list[Text], width: int, style: str = "") -> list[Text]:
    """``lines`` in a rounded box exactly ``width`` cells wide, ``title`` in the top border
    (in ``style``); each line is cropped or padded to fit. Drawn by hand with unstyled borders:
    rich's cost grows with the number of styled spans, and the screen is redrawn ten times a
    second."""
    inner = max(1, width - 4)
    title_text = title if isinstance(title, Text) else Text(title)
    top = Text("╭─ ", no_wrap=True, overflow="crop")
    head = title_text.copy()
    head.truncate(max(0, width - 6), overflow="crop")
    if style:
        head.stylize(style)
    top.append_text(head)
    top.append(" " + "─" * max(0, width - 5 - head.cell_len) + "╮")
    out = [top]
    for line in lines:
        row = Text("│ ", no_wrap=True, overflow="crop")
        row.append_text(line)
        pad = inner - line.cell_len
        if pad < 0:
            row.truncate(inner + 2, overflow="crop")
            pad = 0
        row.append(" " * pad + " │")
        out.append(row)
    out.append(Text("╰" + "─" * max(0, width - 2) + "╯", no_wrap=True, overflow="crop"))
    return out


class Screen:
    """Ready lines as a rich renderable that yields their segments as they are: no wrapping
    or justifying pass (every line already fits), which is most of rich's cost per frame."""

    def __init__(self, lines: list[Text]) -> None:
        self.lines = lines

    def __rich_console__(self, console, options):
        newline = Segment.line()
        for i, line in enumerate(self.lines):
            if i:
                yield newline
            yield from line.render(console)

    @property
    def plain(self) -> str:
        return "\n".join(line.plain for line in self.lines)


def _screen(lines: list[Text]) -> Screen:
    return Screen(lines)


def vehicle_box(v: VehicleSnapshot, width: int = 80, height: int | None = None) -> list[Text]:
    lines = vehicle_lines(v, width - 4)
    kept = _fit(lines, height - 2) if height is not None else [t for _, t in lines]
    return boxed(_title(v), kept, width, "on red" if v.link.lost_link else "")


def render_vehicle(v: VehicleSnapshot, width: int = 80, height: int | None = None) -> Screen:
    """One vehicle's detail pane, at most ``width`` x ``height`` cells (borders included)."""
    return _screen(vehicle_box(v, width, height))


# ---- a fleet --------------------------------------------------------------------------
def fleet_line(v: VehicleSnapshot, selected: bool = False) -> Text:
    """One vehicle in one line: mode, armed, height, speed, error, mission, link."""
    mark = ">" if selected else " "
    link = ("LOST", "bold white on red") if v.link.lost_link else ("ok", "green")
    wp = NONE if v.mission_seq is None else f"{v.mission_seq}/{_f(v.mission_total, 'd')}"
    return _line(f"{mark}V{v.sysid:<3d} ", (f"{v.mode:<9.9s}", "cyan"), " ",
                 ("ARM" if v.armed else "dis", "red" if v.armed else "green"),
                 f"  h {_f(v.height_m, '6.1f')} m  {_f(v.speed_m_s, '4.1f')} m/s"
                 f"  err {_f(v.err_m, '6.2f')} m  wp {wp:<6s} ", link,
                 f" {_duration(v.link.heartbeat_age_s)}")


def fleet_box(snapshot: TelemetrySnapshot, selected: int | None = None, width: int = 80,
              max_rows: int | None = None, total: int | None = None) -> list[Text]:
    """The fleet pane; ``total``: the fleet's size when ``snapshot`` holds only the vehicles on
    screen (``on_screen``)."""
    total = len(snapshot.vehicles) if total is None else total
    if max_rows is not None and total > max_rows:
        hidden = total - max_rows + 1
        rows = [fleet_line(v, v.sysid == selected) for v in snapshot.vehicles[:max_rows - 1]]
        rows.append(_line((f" ... {hidden} more", "dim")))
    else:
        rows = [fleet_line(v, v.sysid == selected) for v in snapshot.vehicles]
    if not rows:
        rows = [_line(("waiting for a vehicle heartbeat ...", "yellow"))]
    return boxed(f"fleet: {total} vehicles", rows, width)


def _fleet_rows(count: int, room: int) -> int:
    # the whole fleet if it fits beside a detail pane of DETAIL_MIN_LINES, else as much as does
    return min(count, max(1, (room - 2) // 3, room - 2 - DETAIL_MIN_LINES))


def on_screen(sysids: list[int], height: int, selected: int | None = None) -> list[int]:
    """The vehicles ``render_dashboard`` draws on a screen ``height`` lines high, of the fleet
    ``sysids`` (sorted): the fleet pane's rows and the detail pane's vehicle. What the dashboard
    snapshots (and decodes in full), so a fleet larger than the screen costs what the screen
    shows."""
    if len(sysids) < 2:
        return list(sysids)
    rows = _fleet_rows(len(sysids), height - 1)
    shown = sysids[:rows - 1] if len(sysids) > rows else list(sysids)
    chosen = selected if selected in sysids else sysids[0]
    if chosen not in shown:
        shown.append(chosen)
    return sorted(shown)


def render_dashboard(snapshot: TelemetrySnapshot, width: int = 80, height: int = 24,
                     selected: int | None = None, waiting: str = "waiting for a vehicle heartbeat ...",
                     total: int | None = None) -> Screen:
    """The whole screen, fitting ``width`` x ``height``: the selected vehicle's detail pane
    (the first vehicle by default), with a fleet pane above it when there are several.
    ``total``: the fleet's size when ``snapshot`` holds only the vehicles ``on_screen``."""
    vehicles = snapshot.vehicles
    total = len(vehicles) if total is None else total
    footer = _line(("q", "bold"), " quit", "" if total < 2 else "   tab/1-9 select vehicle")
    footer.truncate(width, overflow="crop")
    if not vehicles:
        lines = boxed("mavreact dashboard", [_line((waiting, "yellow"))], width)
        return _screen((lines + [footer])[-height:])
    chosen = snapshot.vehicle(selected) if selected is not None else None
    chosen = chosen or vehicles[0]
    lines: list[Text] = []
    room = height - 1  # the footer
    if total > 1:
        rows = _fleet_rows(total, room)
        lines += fleet_box(snapshot, chosen.sysid, width, rows, total)
        room -= rows + 2
    if room >= 3:
        lines += vehicle_box(chosen, width, room)
    lines.append(footer)
    return _screen(lines[:height])


def plain_line(v: VehicleSnapshot) -> str:
    """One plain-text status line for a vehicle (for output that is not a terminal)."""
    p = v.pos_ned_m
    pos = f"N{p[0]:+.2f} E{p[1]:+.2f} D{p[2]:+.2f}" if p else "pos ?"
    wp = "-" if v.mission_seq is None else f"{v.mission_seq}/{_f(v.mission_total, 'd')}"
    link = "LOST" if v.link.lost_link else "ok"
    rtf = "" if v.rtf is None else f" x{v.rtf:.2f}"
    return (f"V{v.sysid} {v.mode} {'armed' if v.armed else 'disarmed'} {v.system_status}"
            + (" CRASHED" if v.crash is not None else "") +
            f" t={_f(v.sim_time_s, '.1f')}s{rtf} {pos} speed={_f(v.speed_m_s, '.2f')}m/s"
            f" err={_f(v.err_m, '.3f')}m wp={wp} link={link} hb={_f(v.link.heartbeat_age_s, '.1f')}s"
            f" {v.link.rate_hz:.0f}msg/s lost={v.link.lost}")
