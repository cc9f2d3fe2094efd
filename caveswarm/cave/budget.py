"""What a cave costs to build, checked before it is built: a cave too big for this machine's
memory is refused with its estimate, rather than killed by the OOM killer hours later.

Peak memory of `caveswarm relays` (cave generation, its ray structure, the relay plan), the
largest user of a cave alone, measured with /usr/bin/time on this machine (paper preset,
0.5 m rings of 48 vertices, 192,000 faces per km):

| main passage | peak RSS |
|---|---|
| 2 km | 402 MB |
| 4 km | 599 MB |
| 8 km | 1,000 MB |

A straight line through the 2 and 8 km points, in faces: 200 MB + 520 bytes per face (a fit of
these measurements; it predicts the 4 km run within 1 %). A 200 km passage, the longest
`cave.length_m` allows, has 38.4 M faces and needs about 20 GB. `caveswarm generate` peaks
within 2 % of the same figures.
"""

from __future__ import annotations

import os

from caveswarm.cave.spec import CaveSpec
from caveswarm.errors import ConfigError

BASE_BYTES = 200e6
BYTES_PER_FACE = 520.0


def mesh_faces(spec: CaveSpec) -> int:
    """Faces of the swept tubes: two per ring vertex per ring, over every passage."""
    length = spec.length_m + spec.n_branches * spec.branch_length_m
    return int(2 * spec.ring_vertices * length / spec.station_step_m)


def memory_estimate_bytes(spec: CaveSpec) -> float:
    """Peak memory (bytes) of building the cave and its queries (the fit above)."""
    return BASE_BYTES + BYTES_PER_FACE * mesh_faces(spec)


def available_bytes() -> float | None:
    """Memory the kernel says can be had now (`MemAvailable`), or None where it cannot say."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


def check_memory(spec: CaveSpec) -> None:
    """`ConfigError` on `cave.length_m` if the cave needs more memory than is available."""
    need = memory_estimate_bytes(spec)
    have = available_bytes()
    if have is not None and need > have:
        raise ConfigError(
            "cave.length_m", spec.length_m,
            f"this cave ({mesh_faces(spec):,} faces) needs about {need / 1e9:.1f} GB of memory "
            f"and {have / 1e9:.1f} GB is available; use a shorter cave, fewer branches or a "
            "coarser mesh (cave.station_step_m, cave.ring_vertices)",
        )  # fmt: skip
