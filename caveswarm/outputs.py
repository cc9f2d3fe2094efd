"""Output paths: checked before the work, written whole or not at all.

Every file or folder a command writes goes through here twice:

1. `check_output(path, field)` before any work starts. It refuses, as one `ConfigError` naming
   the option, a name the file system cannot hold (empty, NUL, longer than the folder allows), a
   folder that does not exist or cannot be written (probed by creating and removing a file
   there, so read-only mounts, /proc and permission bits all count), an existing folder where
   a file is wanted (or the reverse), a suffix not in `suffixes`, and less free space than
   `need_bytes` where the file system reports it.
2. `atomic_write(path, write, field)` for the writing itself (`caveswarm.atomic`, the one
   helper every layer writes with, re-exported here). `write(tmp)` writes a temporary file
   beside `path` (same folder, same suffix, so writers that choose a format by the suffix still
   work); it then replaces `path` in one rename. A failure while writing (a full disk, a
   writer's exception) removes the temporary file and leaves any old `path` as it was; an
   `OSError` becomes one `ConfigError` line.

A new command gets both by calling them::

    from caveswarm.outputs import atomic_write, check_output

    @click.option("-o", "--output", type=click.Path(path_type=Path))
    def my_cmd(output):
        if output is not None:
            check_output(output, "--output", suffixes=(".csv",))   # before the work
        rows = expensive_work()
        if output is not None:
            atomic_write(output, lambda tmp: tmp.write_text(render(rows)), "--output")

Folders of several files (`simulate --out`) are staged in a hidden folder beside the target and
renamed into place (`caveswarm/cli_sim.py`); `check_output(..., kind="dir")` checks them first.
The CLI (`caveswarm.cli.main`) prints any `ConfigError` as one line with exit status 2.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterable
from pathlib import Path

from caveswarm.atomic import atomic_write, why
from caveswarm.errors import ConfigError

# Below this much free space nothing is started: even a small table would not fit beside the
# file system's own reserve, and a command that knows its size asks for more (`need_bytes`).
MIN_FREE_BYTES = 1 << 20
_NAME_MAX = 255  # POSIX's usual limit, used where pathconf cannot say
_PATH_MAX = 4096
# Bytes of a name kept free for what is written beside it: the temporary name of an atomic
# write (a dot, a random part and the suffix) and a sidecar (`cave.glb.json`).
_NAME_RESERVE = 40


def _limit(folder: Path, name: str, default: int) -> int:
    try:
        return int(os.pathconf(folder, name))
    except (OSError, ValueError, AttributeError):
        return default


def check_output(
    path: str | os.PathLike[str],
    field: str,
    *,
    kind: str = "file",
    suffixes: Iterable[str] | None = None,
    need_bytes: int = MIN_FREE_BYTES,
) -> Path:
    """`path` as a Path if a file (or, `kind="dir"`, a folder) can be written there now;
    otherwise a `ConfigError` naming `field`, the path and the reason."""
    text = os.fspath(path)
    if not text or "\x00" in text:
        raise ConfigError(field, text, "must be a non-empty path without NUL characters")
    p = Path(text)
    if suffixes is not None:
        allowed = tuple(s.lower() for s in suffixes)
        if p.suffix.lower() not in allowed:
            raise ConfigError(field, text, f"suffix must be one of {', '.join(allowed)}")
    # Lengths first: a name too long makes even `exists()` fail.
    parent = p.absolute().parent
    name_max = _limit(parent, "PC_NAME_MAX", _NAME_MAX) - _NAME_RESERVE
    if len(os.fsencode(p.name)) > name_max:
        raise ConfigError(field, text, f"its name is longer than the {name_max} bytes allowed")
    path_max = _limit(parent, "PC_PATH_MAX", _PATH_MAX)
    if len(os.fsencode(str(p.absolute()))) >= path_max:
        raise ConfigError(field, text, f"the path is longer than the {path_max} bytes allowed")
    try:
        exists, is_dir = p.exists(), p.is_dir()
    except OSError as exc:  # a component too long, a loop of links
        raise ConfigError(field, text, f"cannot be used ({why(exc)})") from None
    if exists:
        if kind == "file" and is_dir:
            raise ConfigError(field, text, "is a folder; give a file name")
        if kind == "dir" and not is_dir:
            raise ConfigError(field, text, "exists and is not a folder")
    folder = p if (kind == "dir" and is_dir) else parent
    if not folder.is_dir():
        raise ConfigError(field, text, f"its folder {folder} does not exist")
    _probe(folder, field, text)
    try:
        free = shutil.disk_usage(folder).free
    except OSError:  # not known here: the write itself will say
        free = None
    if free is not None and free < need_bytes:
        raise ConfigError(
            field, text, f"{folder} has {free:,} bytes free, {need_bytes:,} are needed"
        )
    return p


def _probe(folder: Path, field: str, text: str) -> None:
    """Create and remove a file in `folder`: the only test that read-only mounts, virtual file
    systems (/proc) and permission bits (also for root) all answer truthfully."""
    try:
        fd, tmp = tempfile.mkstemp(prefix=".caveswarm-probe-", dir=folder)
    except OSError as exc:
        raise ConfigError(
            field, text, f"its folder {folder} is not writable ({why(exc)})"
        ) from None
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(tmp)


__all__ = ["atomic_write", "check_output"]
