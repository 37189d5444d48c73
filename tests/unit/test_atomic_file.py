"""The one atomic write: the target is whole, keeps its permissions, and a failed write
leaves it as it was with no temporary file behind."""
from __future__ import annotations

import os
import stat

import pytest

from mavreact.atomic_file import write_atomic


def _mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


def test_that_text_and_bytes_replace_the_file_whole(tmp_path):
    path = tmp_path / "a.txt"
    write_atomic(path, "one\ntwo\n", new_mode=0o644)
    assert path.read_bytes() == b"one\ntwo\n" and _mode(path) == 0o644
    write_atomic(path, b"\x00\x01")
    assert path.read_bytes() == b"\x00\x01" and _mode(path) == 0o644  # an existing file keeps its mode
    write_atomic(tmp_path / "b", "x")
    assert _mode(tmp_path / "b") == 0o600
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b"]


def test_that_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    path = tmp_path / "keep.txt"
    path.write_text("old")

    with pytest.raises(TypeError):
        write_atomic(path, 12345)  # type: ignore[arg-type]
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["keep.txt"]
    with pytest.raises(OSError):
        write_atomic(tmp_path / "missing" / "x.txt", "x")
