"""Rock falls that closed a passage: the hops and the radio links they cut.

A closed fall is (passage, station m). A straight way from a to b crosses it when a or b lies on
that passage and the fall's station lies between their stations; hops that cross one are refused
and radio links that cross one are cut.
"""

from __future__ import annotations

import numpy as np

from caveswarm.cave import Cave


def crosses_rockfall(
    cave: Cave, closed: list[tuple[int, float]], a: np.ndarray, b: np.ndarray
) -> np.ndarray:
    """(K,) bool: does the way from a[k] to b[k] (K, 3) cross any of the `closed` falls?"""
    out = np.zeros(len(a), bool)
    if not closed:
        return out
    sa, _, pa = cave.locate(a)
    sb, _, pb = cave.locate(b)
    for passage, station in closed:
        out |= ((pa == passage) | (pb == passage)) & (
            (np.minimum(sa, sb) <= station) & (np.maximum(sa, sb) >= station)
        )
    return out


def cut_links(links, pos: np.ndarray, cave: Cave, closed: list[tuple[int, float]]):
    """`links` (a radio `Links` over nodes at `pos`) without those that cross a closed fall."""
    if not closed or links.n_links == 0:
        return links
    cut = crosses_rockfall(cave, closed, pos[links.pairs[:, 0]], pos[links.pairs[:, 1]])
    if not cut.any():
        return links
    keep = ~cut
    return type(links)(
        links.n_nodes,
        links.pairs[keep],
        links.dist_m[keep],
        links.los[keep],
        links.quality[keep],
        links.rate_bps[keep],
        links.snr_db[keep] if links.snr_db.size else links.snr_db,
    )
