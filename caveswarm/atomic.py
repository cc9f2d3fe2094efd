"""Files written whole or not at all: the one atomic-write helper every layer uses.

`atomic_write(path, write)` calls `write` on a temporary file beside `path` (same folder, so
the final rename stays on one file system; same suffix, so writers that choose a format by the
suffix, such as matplotlib's `savefig` or ffmpeg, still do), then renames it over `path` in
one `os.replace`. A failure while writing (a full disk, the writer's own exception, an
interrupt) removes the temporary file and leaves any old `path` as it was.

It depends on the standard library and `caveswarm.errors` alone, so the cave, the simulation,
the figures and the CLI can all import it (docs/architecture.md).
"""

from __future__ import annotations

import contextlib
import errno
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from caveswarm.errors import ConfigError


def atomic_write(
    path: str | os.PathLike[str],
    write: Callable[[Any], Any],
    field: str | None = "output",
    mode: str | None = None,
) -> Path:
    """Call `write` on a temporary file beside `path`, then rename it to `path`.

    `write(tmp)` gets the temporary file's `Path`; with `mode` ("w" or "wb") it gets that file
    opened in that mode instead (closed before the rename). The file gets the permissions a
    plain `open` would give (mkstemp makes it private). With `field`, an `OSError` becomes one
    `ConfigError` naming `field` (what the CLI prints as one line); with `field=None` it
    propagates. Any other exception propagates after the clean-up.
    """
    p = Path(path)
    try:
        fd, name = tempfile.mkstemp(
            prefix=f".{p.stem[:64]}.", suffix=p.suffix, dir=p.absolute().parent
        )
    except OSError as exc:
        if field is None:
            raise
        raise _unwritable(field, path, exc) from None
    os.close(fd)
    tmp = Path(name)
    try:
        if mode is None:
            write(tmp)
        else:
            with open(tmp, mode) as f:
                write(f)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, p)
    except OSError as exc:
        _discard(tmp)
        if field is None:
            raise
        raise _unwritable(field, path, exc) from None
    except BaseException:
        _discard(tmp)
        raise
    return p


def why(exc: OSError) -> str:
    """The reason of an `OSError` in a few words (its strerror, or its errno's name)."""
    return exc.strerror or errno.errorcode.get(exc.errno or 0, type(exc).__name__)


def _unwritable(field: str, path: str | os.PathLike[str], exc: OSError) -> ConfigError:
    return ConfigError(field, os.fspath(path), f"cannot be written ({why(exc)})")


def _discard(tmp: Path) -> None:
    with contextlib.suppress(OSError):
        tmp.unlink()


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
