"""Atomic writes: a failure at any point (a full disk included) leaves the old file, no temp."""

from __future__ import annotations

import errno
import os

import numpy as np
import pytest

from harness.core import atomic as records


def test_atomic_write_replaces_whole_files(tmp_path):
    path = tmp_path / "a" / "trial.json"
    records.atomic_write_json(path, {"x": 1, "arr": np.arange(3), "f": np.float32(0.5)})
    assert records.read_json(path) == {"x": 1, "arr": [0, 1, 2], "f": 0.5}
    records.atomic_write_npz(tmp_path / "t.npz", {"t": np.linspace(0, 1, 5)})
    with np.load(tmp_path / "t.npz") as data:
        np.testing.assert_array_equal(data["t"], np.linspace(0, 1, 5))


def test_full_disk_keeps_the_old_file_and_leaves_no_temporary(tmp_path, monkeypatch):
    path = tmp_path / "trial.json"
    records.atomic_write_json(path, {"status": "ok"})

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "fsync", full)
    with pytest.raises(OSError) as info:
        records.atomic_write_json(path, {"status": "half"})
    assert info.value.errno == errno.ENOSPC
    assert records.read_json(path) == {"status": "ok"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trial.json"]


def test_read_json_of_a_corrupt_or_missing_file_is_none(tmp_path):
    (tmp_path / "bad.json").write_text('{"trial_id": ')
    assert records.read_json(tmp_path / "bad.json") is None
    assert records.read_json(tmp_path / "missing.json") is None
