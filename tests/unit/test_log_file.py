"""``mavreact.log_file.LogFile``: a full disk stops the file once, keeps whole records, never raises."""
from __future__ import annotations

import os
import subprocess

import pytest

from mavreact.log_file import LogFile


@pytest.fixture
def tiny_disk(tmp_path):
    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root")
    where = tmp_path / "disk"
    where.mkdir()
    subprocess.run(["mount", "-t", "tmpfs", "-o", "size=16k", "tmpfs", str(where)], check=True)
    try:
        yield where
    finally:
        subprocess.run(["umount", "-l", str(where)], check=False)


def test_that_a_full_disk_stops_the_file_once_with_whole_records_kept(tiny_disk):
    said = []
    f = LogFile(tiny_disk / "log.csv", said.append, chunk_bytes=1000)
    record = b"x" * 99 + b"\n"
    for _ in range(1000):  # 100 kB into 16 kB
        f.write(record)
    f.close()
    assert f.failed and f.error == "No space left on device"
    assert len(said) == 1 and said[0].startswith("No space left on device: stopped writing")
    data = (tiny_disk / "log.csv").read_bytes()
    assert len(data) == f.bytes_written and 0 < len(data) <= 16384
    assert len(data) % len(record) == 0 and set(data.split(b"\n")[:-1]) == {b"x" * 99}
    assert len(data) > 16384 - 2 * 4096  # all that fits is kept (record by record after the failure)


def test_that_an_unwritable_device_never_raises():
    said = []
    f = LogFile("/dev/full", said.append)
    f.write("a,b\n")
    f.flush()
    f.write("c,d\n")  # after the failure: nothing, no error
    f.close()
    assert f.failed and len(said) == 1
