"""The one atomic-write helper: a file appears whole or not at all, with the usual mode."""

from __future__ import annotations

import os
import stat

import pytest

from caveswarm import outputs
from caveswarm.atomic import atomic_write
from caveswarm.errors import ConfigError


def test_writes_whole_with_the_permissions_of_open(tmp_path):
    target = tmp_path / "table.csv"
    seen = []

    def write(tmp):
        seen.append(tmp)
        assert tmp.parent == tmp_path and tmp.suffix == ".csv" and tmp != target
        tmp.write_text("a,b\n")

    assert atomic_write(target, write) == target
    assert target.read_text() == "a,b\n"
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE(target.stat().st_mode) == 0o666 & ~mask
    assert not seen[0].exists()
    assert outputs.atomic_write is atomic_write  # the CLI's helper is this one


def test_open_file_modes(tmp_path):
    atomic_write(tmp_path / "a.bin", lambda f: f.write(b"\x00\x01"), mode="wb")
    atomic_write(tmp_path / "a.txt", lambda f: f.write("text"), mode="w")
    assert (tmp_path / "a.bin").read_bytes() == b"\x00\x01"
    assert (tmp_path / "a.txt").read_text() == "text"


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "out.json"
    target.write_text("old")

    def full_disk(tmp):
        tmp.write_text("half")
        raise OSError(28, "No space left on device")

    with pytest.raises(ConfigError, match=r"--output.*cannot be written \(No space left"):
        atomic_write(target, full_disk, "--output")
    with pytest.raises(OSError, match="No space left"):
        atomic_write(target, full_disk, field=None)

    def interrupted(f):
        f.write("half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        atomic_write(target, interrupted, mode="w")
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]


def test_a_missing_folder_is_one_config_error(tmp_path):
    with pytest.raises(ConfigError, match="cannot be written"):
        atomic_write(tmp_path / "no" / "such.txt", lambda tmp: tmp.write_text("x"), "--output")
