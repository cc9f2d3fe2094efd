"""The command line: exit codes, one-line errors, nothing half-written."""

from __future__ import annotations

import subprocess
import sys

import pytest


def run(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "caveswarm.cli", *args], capture_output=True, text=True, cwd=cwd
    )


def test_version_and_help():
    out = run("--version")
    assert out.returncode == 0 and "caveswarm" in out.stdout
    out = run("--help")
    assert out.returncode == 0 and "generate" in out.stdout
    out = run("generate", "--help")
    for word in ("--preset", "kazumura", "--length", "--skylight-depth", "--boulders-per-100m"):
        assert word in out.stdout


def test_generate_writes_mesh_preview_and_summary(tmp_path):
    out = run(
        "generate",
        "--preset",
        "paper",
        "--length",
        "120",
        "--seed",
        "7",
        "-o",
        str(tmp_path / "cave.glb"),
        "--preview",
        str(tmp_path / "cave.png"),
    )
    assert out.returncode == 0, out.stderr
    for key in ("volume", "wall area", "faces", "min centreline clearance", "build time"):
        assert key in out.stdout
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["cave.glb", "cave.glb.json", "cave.png"]


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--preset", "atlantis"], "cave.preset"),
        (["--length", "-5"], "cave.length_m"),
        (["--width", "0.2"], "cave.width_m"),
        (["-o", "/no/such/dir/cave.glb"], "--output"),
        (["-o", "cave.xyz"], "--output"),
        (["--preview", "cave.gif"], "--preview"),
    ],
)
def test_user_mistakes_are_one_line_exit_2(tmp_path, args, needle):
    out = (
        run("generate", "--length", "50", *args, cwd=tmp_path)
        if "--length" not in args
        else run("generate", *args, cwd=tmp_path)
    )
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0]
    assert "Traceback" not in out.stderr
    assert list(tmp_path.iterdir()) == []


def test_failed_save_leaves_no_partial_file(tmp_path, paper_cave, monkeypatch):
    def broken_export(file_obj, file_type):
        file_obj.write(b"half a mesh")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(paper_cave.mesh, "export", broken_export)
    from caveswarm.errors import ConfigError

    with pytest.raises(ConfigError, match="cannot be written"):
        paper_cave.save(tmp_path / "cave.glb")
    assert list(tmp_path.iterdir()) == []
