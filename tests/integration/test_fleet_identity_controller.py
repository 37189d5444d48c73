"""Three vehicles flown by one ``controller --and`` process fly bit for bit as the same three
flown by one controller process each (the controller's side of issue 23's identity check):
identical truth logs, on the EKF with realistic sensors, fixed seeds, equal sim time. The grouped
simulator flies the compiled physics (``sitl.compiled``, its default in a fleet process), the lone
ones the Python function, so the same check holds the two to each other.

The grouped controller runs with the sim link carrier rule at its default ('auto': carried when
this installation's simulator carries, ``group.simulator_carries``) and off; each must give the
flights of the lone controllers."""
from __future__ import annotations

import signal

import pytest
from conftest import allocate_instance
from test_sitl_process import wait_for_line

from mavreact.vehicle.group import simulator_carries

pytestmark = pytest.mark.integration

EXIT_AFTER_S = 24.0  # the EKF aligns, passes its GPS checks (10 s), takes off and flies to the set-point
SEEDS = (11, 12, 13)


def _sitl_args(i: int, k: int, truth: str) -> list[str]:
    return ["--instance", str(i), "--speed", "max", "--sensors", "realistic", "--seed", str(SEEDS[k]),
            "--initial-position", f"0,{3 * k},0", "--truth-csv", truth]


def _controller_args(i: int, k: int) -> list[str]:
    return ["--instance", str(i), "--gcs", f"127.0.0.1:{18570 + i}", "--api", "none", "--estimator", "ekf",
            "--fly-setpoint", f"1,{3 * k + 1},-2", "--exit-after", str(EXIT_AFTER_S)]


def _finish(processes, sims, controllers) -> None:
    for c in controllers:
        assert c.wait(timeout=240) == 0, processes.log(c)
    for s in sims:
        s.send_signal(signal.SIGTERM)
    for s in sims:
        assert s.wait(timeout=30) == 0, processes.log(s)


def _fly_alone(processes, tmp_path) -> list[str]:
    i = allocate_instance(3)
    sims, controllers, truths = [], [], []
    for k in range(3):
        truths.append(str(tmp_path / f"alone{k}.csv"))
        sims.append(processes.mavreact("sitl", *_sitl_args(i + k, k, truths[k])))
    for k in range(3):
        wait_for_line(processes, sims[k], f"sitl instance {i + k} listening on tcp")
        controllers.append(processes.mavreact("controller", *_controller_args(i + k, k)))
    _finish(processes, sims, controllers)
    return [open(t).read() for t in truths]


def _fly_grouped(processes, tmp_path, name: str, *extra: str) -> tuple[list[str], str]:
    i = allocate_instance(3)
    truths = [str(tmp_path / f"{name}{k}.csv") for k in range(3)]
    argv = ["sitl"]
    for k in range(3):
        argv += (["--and"] if k else []) + _sitl_args(i + k, k, truths[k])
    sim = processes.mavreact(*argv)
    wait_for_line(processes, sim, f"sitl instance {i + 2} listening on tcp")
    argv = ["-v", "controller", *extra]  # -v: the group's log says when it carries
    for k in range(3):
        argv += (["--and"] if k else []) + _controller_args(i + k, k)
    controller = processes.mavreact(*argv)
    _finish(processes, [sim], [controller])
    steps, compiled = _steps_compiled(processes.log(sim))
    assert compiled == steps > 0  # the fleet process flew every step on the compiled physics (``--jit auto``)
    return [open(t).read() for t in truths], processes.log(controller)


def _steps_compiled(sim_log: str) -> tuple[int, int]:
    """The vehicle steps of a fleet simulator's exit summary, and how many of them were compiled."""
    words = next(line for line in sim_log.splitlines() if " vehicle steps, " in line).split()
    return int(words[1]), int(words[words.index("compiled;") - 1])


def test_that_three_vehicles_in_one_controller_process_fly_as_three_processes_bit_for_bit(processes, tmp_path):
    alone = _fly_alone(processes, tmp_path)
    for k, log in enumerate(alone):
        rows = log.splitlines()
        assert len(rows) > 100 * EXIT_AFTER_S * 0.99  # 100 Hz truth over the whole flight
        n, e, d = (float(x) for x in rows[-1].split(",")[1:4])
        # it flew there (to the GPS's wander: realistic sensors)
        assert abs(n - 1) < 1.5 and abs(e - (3 * k + 1)) < 1.5 and abs(d + 2) < 1.0, rows[-1]
    auto, log = _fly_grouped(processes, tmp_path, "auto")
    assert auto == alone
    assert ("sim link carrier on" in log) == simulator_carries()
    off, log = _fly_grouped(processes, tmp_path, "off", "--sim-carrier", "off")
    assert off == alone
    assert "sim link carrier on" not in log
