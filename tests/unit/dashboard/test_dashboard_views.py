"""Dashboard views rendered as text from snapshots built out of real MAVLink frames."""
from __future__ import annotations

import dataclasses
import io
import math

import _dashboard_frames as f
import pytest
from rich.cells import cell_len
from rich.console import Console

from mavreact.dashboard import TelemetryTracker
from mavreact.dashboard.views import bar, plain_line, render_dashboard, sparkline


def flying_tracker(sysids=(1,), wall_end: float = 5.0, heartbeat_until: float | None = None) -> TelemetryTracker:
    """Vehicles in MISSION, armed, at N 5 E -2 D -10, streaming for ``wall_end`` s."""
    tr, g = TelemetryTracker(), f.Ground()
    for sysid in sysids:
        v = f.Vehicle(sysid)
        for k in range(int(wall_end * 10) + 1):
            wall = k * 0.1
            t_ms = k * 100
            if k % 10 == 0 and (heartbeat_until is None or wall <= heartbeat_until):
                tr.feed(g.parse(v.frame(f.heartbeat(f.PX4_AUTO, f.SUB_MISSION, armed=True))), wall)
            for msg in (f.attitude(t_ms, math.radians(10), math.radians(-5), math.radians(90), 0.3, 0.4, 1.2),
                        f.local_position(t_ms, 5.0, -2.0, -10.0, 3.0, 4.0, 0.0),
                        f.global_position(t_ms, 473977420, 85455940, 498000, 10000),
                        f.servo(t_ms * 1000, (1500, 1620, 1480, 2000)),
                        f.named(t_ms, "RCT_T", 42.6), f.named(t_ms, "RCT_TX", 3.0),
                        f.named(t_ms, "RCT_TY", -4.0), f.named(t_ms, "RCT_TZ", 0.0),
                        f.named(t_ms, "RCT_ERR", 0.25 + 0.001 * k), f.mission_current(2, 7)):
                tr.feed(g.parse(v.frame(msg)), wall)
        tr.feed(g.parse(v.frame(f.statustext(4, "Mission: item 1 reached"))), wall_end)
        tr.feed(g.parse(v.frame(f.statustext(6, "Mission: heading to item 2"))), wall_end)
    return tr


def render(renderable, width=80, height=24) -> list[str]:
    console = Console(file=io.StringIO(), width=width, height=height, color_system=None, legacy_windows=False)
    console.print(renderable, end="")
    return console.file.getvalue().rstrip("\n").split("\n")


def assert_fits(lines: list[str], width: int, height: int) -> None:
    assert len(lines) <= height, "\n".join(lines)
    for line in lines:
        assert cell_len(line) <= width, line


def test_that_one_vehicle_fits_80x24_and_shows_its_values_formatted():
    snap = flying_tracker().snapshot(5.0)
    lines = render(render_dashboard(snap, 80, 24))
    assert_fits(lines, 80, 24)
    text = "\n".join(lines)
    assert "V1" in lines[0] and "MISSION" in lines[0] and "ARMED" in lines[0] and "ACTIVE" in lines[0]
    assert "link OK" in text and "LOST" not in text
    assert "N    +5.00  E    -2.00  D   -10.00 m" in text
    assert "speed 5.00 m/s" in text
    assert "47.3977420N  8.5455940E  498.00 m AMSL" in text and "height 10.00 m" in text
    assert "roll  +10.0°  pitch   -5.0°  yaw   +90.0°" in text
    # |ω| = |(0.3, 0.4, 1.2)| = 1.3 rad/s against α/kω = 5/3: 78 %
    assert "|ω|  1.30 rad/s" in text and " 78% of α/kω 1.67" in text
    # |τ| = |(3, -4, 0)| = 5 N m = 100 % of α
    assert "|τ|  5.00 N m" in text and "100% of α 5.00" in text and "T 42.6 N" in text
    assert "τx  +3.00  τy  -4.00  τz  +0.00 N m" in text
    # SERVO_OUTPUT_RAW 1500/1620/1480/2000 µs -> 0.50 0.62 0.48 1.00 (0.62 x 8 cells = 4.96 ~ 5)
    assert "1 ████░░░░ 0.50" in text and "2 █████░░░ 0.62" in text and "4 ████████ 1.00" in text
    assert "item 2 of 7" in text
    assert "  0.300 m" in text and "max 0.30" in text  # the last RCT_ERR, 0.25 + 0.001*50
    assert "Mission: heading to item 2" in text and "Mission: item 1 reached" in text
    assert "signing unsigned" in text and "lost 0 (0.0%)" in text


def test_that_a_fleet_of_three_fits_80x24_with_one_line_each_and_the_selected_detail():
    snap = flying_tracker((1, 2, 3)).snapshot(5.0)
    lines = render(render_dashboard(snap, 80, 24, selected=2))
    assert_fits(lines, 80, 24)
    fleet = [line for line in lines if "MISSION   ARM" in line]
    assert len(fleet) == 3
    assert any(line.startswith("│ >V2") for line in lines)
    assert any("V2 MISSION  ARMED" in line for line in lines)  # the detail pane is vehicle 2
    assert "h   10.0 m   5.0 m/s  err   0.30 m  wp 2/7" in "\n".join(lines)
    assert "tab/1-9 select vehicle" in lines[-1]


@pytest.mark.parametrize("width, height", [(80, 24), (80, 12), (60, 20), (120, 40), (80, 8)])
def test_that_the_screen_never_wraps_or_overflows(width, height):
    for sysids in ((1,), (1, 2, 3), tuple(range(1, 13))):
        snap = flying_tracker(sysids, wall_end=1.0).snapshot(1.0)
        assert_fits(render(render_dashboard(snap, width, height), width, height), width, height)


def test_that_a_short_screen_drops_detail_but_keeps_the_essentials():
    snap = flying_tracker().snapshot(5.0)
    lines = render(render_dashboard(snap, 80, 10), 80, 10)
    text = "\n".join(lines)
    assert_fits(lines, 80, 10)
    assert "MISSION" in text and "N    +5.00" in text and "link OK" in text
    assert "Mission: item 1 reached" not in text  # older STATUSTEXT went first


def test_that_a_silent_vehicle_shows_link_lost_and_no_rate():
    snap = flying_tracker(wall_end=5.0, heartbeat_until=1.0).snapshot(9.0)
    lines = render(render_dashboard(snap, 80, 24))
    assert_fits(lines, 80, 24)
    assert "LINK LOST" in lines[0]
    assert "link LOST  hb 8.0 s  0 msg/s" in "\n".join(lines)
    assert "link=LOST hb=8.0s" in plain_line(snap.vehicles[0])


def test_that_no_vehicle_says_it_is_waiting():
    lines = render(render_dashboard(TelemetryTracker().snapshot(0.0), 80, 24))
    assert_fits(lines, 80, 24)
    assert any("waiting for a vehicle heartbeat" in line for line in lines)


def test_that_plain_lines_carry_the_key_values():
    line = plain_line(flying_tracker().snapshot(5.0).vehicles[0])
    assert line.startswith("V1 MISSION armed ACTIVE t=5.0s x1.00 N+5.00 E-2.00 D-10.00 speed=5.00m/s")
    assert "err=0.300m wp=2/7 link=ok" in line


def test_bar_fills_in_eighths_and_clips():
    assert bar(0.0, 8) == "░" * 8
    assert bar(1.0, 8) == "█" * 8
    assert bar(2.0, 8) == "█" * 8 and bar(-1.0, 4) == "░" * 4
    assert bar(0.5, 8) == "████░░░░"
    assert bar(1 / 16, 8) == "▌░░░░░░░"  # half a cell
    assert bar(None, 3) == "░░░"
    assert all(len(bar(x / 100, 10)) == 10 for x in range(101))


def test_sparkline_bins_take_the_maximum_and_scale_to_the_peak():
    samples = [(t * 0.5, 1.0 if t == 10 else 0.0) for t in range(120)]  # 60 s, one spike at 5 s
    s = sparkline(samples, 60, 60.0, end_s=60.0)
    assert len(s) == 60
    assert s[5] == "█" and s.count("█") == 1 and set(s) - {"█"} == {"▁"}
    assert sparkline([], 10, 60.0) == " " * 10
    half = sparkline([(59.0, 0.5)], 4, 60.0, end_s=60.0, top=1.0)
    assert half == "   ▅"  # 0.5 of the top, rounded to the nearest of 8 levels; empty bins blank


def test_that_keys_quit_and_select_vehicles():
    from mavreact.dashboard.live import LiveDashboard
    dash = LiveDashboard([], interactive=False)
    dash.tracker = flying_tracker((3, 5, 9), wall_end=0.5)
    dash.key("\t")
    assert dash.selected == 5  # from the first (shown by default) to the next
    dash.key("\t")
    dash.key("\t")
    assert dash.selected == 3  # wraps around
    dash.key("3")
    assert dash.selected == 9
    dash.key("7")  # no seventh vehicle: nothing changes
    assert dash.selected == 9 and not dash.quit
    dash.key("q")
    assert dash.quit


def test_that_fleet_lines_keep_their_columns_for_three_digit_sysids_and_missing_values():
    from mavreact.dashboard.views import fleet_line
    snap = flying_tracker(sysids=(121, 9)).snapshot(5.0)
    full = {v.sysid: v for v in snap.vehicles}
    blank = dataclasses.replace(full[9], err_m=None, rel_alt_m=None, pos_ned_m=None, speed_m_s=None)  # nothing known yet
    lines = [render(fleet_line(v))[0] for v in (full[121], full[9], blank)]
    assert lines[0].startswith(" V121 MISSION") and lines[1].startswith(" V9   MISSION")
    columns = [[line.index(word) for word in (" h ", " m/s", "err", " wp ")] for line in lines]
    assert columns[0] == columns[1] == columns[2], "\n".join(lines)


def test_that_a_fleet_of_twelve_is_listed_whole_on_80x24_above_a_short_detail_pane():
    snap = flying_tracker(tuple(range(1, 13)), wall_end=1.0).snapshot(1.0)
    lines = render(render_dashboard(snap, 80, 24, selected=5))
    assert_fits(lines, 80, 24)
    listed = [line for line in lines if line.startswith("│  V") or line.startswith("│ >V")]
    assert len(listed) == 12 and "more" not in "\n".join(lines)
    assert any("V5 MISSION  ARMED" in line for line in lines)  # the detail pane is still there
    many = flying_tracker(tuple(range(1, 31)), wall_end=1.0).snapshot(1.0)
    text = "\n".join(render(render_dashboard(many, 80, 24), 80, 24))
    assert "... 19 more" in text  # 30 do not fit: 11 lines, then how many are not shown


def test_that_the_fence_line_shows_the_state_and_the_action():
    from mavreact.dashboard.snapshot import VehicleSnapshot
    from mavreact.dashboard.views import render_vehicle
    quiet = render_vehicle(VehicleSnapshot(1), width=80).plain
    assert "fence" not in quiet  # a vehicle without a fence shows no fence line
    inside = render_vehicle(VehicleSnapshot(1, fence_enabled=True, fence_breaches=0, fence_action=2), width=80).plain
    assert "fence inside   breaches 0   action hold" in inside
    breach = render_vehicle(VehicleSnapshot(1, fence_enabled=True, fence_breached=True, fence_breaches=1,
                                            fence_action=3), width=80).plain
    assert "fence BREACH   breaches 1   action return" in breach


def test_that_the_dashboard_names_the_controller_and_its_bound():
    snap = flying_tracker().snapshot(5.0)
    v = snap.vehicle(1)
    ff = dataclasses.replace(snap, vehicles=(dataclasses.replace(v, controller=1),))
    text = "\n".join(render(render_dashboard(ff, 100, 40), 100, 40))
    # |ω| = 1.3 rad/s against ω_B = (5/3)·√(0.1377/0.082) = 2.16: 60 %
    assert " 60% of ω_B 2.16" in text and "reactive-ff |w|<=2.16 |tau|<=5.0" in text
    se3 = dataclasses.replace(snap, vehicles=(dataclasses.replace(v, controller=2),))
    text = "\n".join(render(render_dashboard(se3, 100, 40), 100, 40))
    assert "se3: no proven bound" in text


def test_that_a_crash_the_vehicle_passes_on_is_named_on_the_title_and_the_plain_line():
    tr = flying_tracker()
    v, g = f.Vehicle(1), f.Ground()
    assert tr.snapshot(5.0).vehicles[0].crash is None
    tr.feed(g.parse(v.frame(f.statustext(2, "crash: hit ground 11.2 m/s, tilt 95 deg"))), 5.0)
    snap = tr.snapshot(5.0)
    assert snap.vehicles[0].crash == "crash: hit ground 11.2 m/s, tilt 95 deg"
    lines = render(render_dashboard(snap, 80, 24))
    assert_fits(lines, 80, 24)
    assert "CRASHED" in lines[0] and "crash: hit ground 11.2 m/s" in "\n".join(lines)
    assert " CRASHED t=" in plain_line(snap.vehicles[0])
