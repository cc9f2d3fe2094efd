"""Inputs read the same way everywhere: text files as UTF-8 (a byte-order mark accepted), seeds
as whole numbers a generator accepts. Each mistake is one `ConfigError` naming the field.

Scenario and sweep files go through `read_text`; a command's `--seed` through `check_seed`.
"""

from __future__ import annotations

import os
from pathlib import Path

from caveswarm.errors import ConfigError

# Larger input files are refused before they are read: a scenario or sweep file is a few kB,
# and reading a multi-gigabyte file by mistake (a mesh, a database) would only exhaust memory.
MAX_TEXT_BYTES = 16 << 20
SEED_RANGE = "a whole number in [0, 2^63)"


def read_text(path: str | os.PathLike[str], field: str, what: str = "file") -> str:
    """The text of `path` as UTF-8 (a leading byte-order mark, as Windows editors write it,
    dropped); any other encoding, a folder or an unreadable file is a `ConfigError`."""
    p = Path(path)
    try:
        size = p.stat().st_size
        if p.is_dir():
            raise ConfigError(field, str(p), f"is a folder, not a {what}")
        if size > MAX_TEXT_BYTES:
            raise ConfigError(field, str(p), f"is {size:,} bytes; a {what} is at most 16 MiB")
        data = p.read_bytes()
    except FileNotFoundError:
        raise ConfigError(field, str(p), "no such file") from None
    except OSError as exc:
        raise ConfigError(field, str(p), f"cannot be read ({exc.strerror or exc})") from None
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise ConfigError(field, str(p), "is UTF-16 text; save it as UTF-8")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ConfigError(
            field,
            str(p),
            f"is not UTF-8 text (byte {exc.start}: {data[exc.start]:#04x}); save it as UTF-8",
        ) from None
    if "\x00" in text:
        raise ConfigError(field, str(p), "holds NUL characters; it is not a text file")
    return text


def check_seed(seed: object, field: str = "--seed") -> int:
    """`seed` if it is a whole number in [0, 2^63) (what `np.random.SeedSequence` and the
    scenario accept); booleans are not numbers here."""
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
        raise ConfigError(field, seed, f"must be {SEED_RANGE}")
    return seed
