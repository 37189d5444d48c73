"""``analyze roa --scheduler``: the Monte Carlo flown on a real Dask cluster (a ``dask scheduler``
and two ``dask worker`` processes on loopback) gives the very result of the local run."""
from __future__ import annotations

import sys

import numpy as np
import pytest
from conftest import REPO, free_tcp_port
from test_campaign_cluster import wait_port

from mavreact.analysis.roa import RoaConfig, make_setup, run_roa
from mavreact.errors import OperationFailed

pytestmark = pytest.mark.integration


def test_that_the_cluster_gives_the_local_result(processes):
    from distributed import Client

    port = free_tcp_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {"PYTHONPATH": str(REPO)}
    processes.start(sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port", str(port),
                    "--no-dashboard", name="dask-scheduler", env=env)
    wait_port(port)
    for name in ("w1", "w2"):
        processes.start(sys.executable, "-m", "dask", "worker", address, "--nthreads", "1", "--no-dashboard",
                        "--name", name, name=f"dask-{name}", env=env)
    with Client(address, timeout="30s") as client:
        client.wait_for_workers(2, timeout=90)
    setup = make_setup("norm", "exp", "ideal", None)
    config = RoaConfig(samples=160, seed=3, duration_s=4.0)
    local = run_roa(setup, config, workers=1)
    remote = run_roa(setup, config, scheduler=address)
    np.testing.assert_array_equal(remote.settle_s, local.settle_s)
    np.testing.assert_array_equal(remote.final_error_m, local.final_error_m)
    assert np.isfinite(local.final_error_m).sum() > 100  # real outcomes, not all diverged


def test_that_no_scheduler_there_is_one_line():
    with pytest.raises(OperationFailed, match="no Dask scheduler answers there"):
        run_roa(make_setup("norm", "exp", "ideal", None), RoaConfig(samples=8, duration_s=1.0),
                scheduler=f"tcp://127.0.0.1:{free_tcp_port()}")
