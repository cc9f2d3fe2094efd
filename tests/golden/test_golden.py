"""Golden figures: the project's headline outputs against the values stored in golden.json.

A figure that moved beyond its stated tolerance (`figures.TOLERANCES`) fails its group's test,
naming the figure, the stored value and the new one. If the change is meant, store the new
values with `python -m tests.golden.update` and commit them (docs/reproducibility.md).
"""

from __future__ import annotations

import pytest

from tests.golden.figures import GROUPS, compare, versions
from tests.golden.update import load


@pytest.mark.parametrize("group", list(GROUPS))
def test_golden_figures_unchanged(group):
    doc = load()
    new = GROUPS[group]()
    moved = compare(group, doc["figures"], new)
    if moved:
        now = versions()
        was = doc["measured_with"]
        bumped = [f"{k} {was.get(k)} -> {v}" for k, v in now.items() if was.get(k) != v]
        pytest.fail(
            f"{len(moved)} golden figure(s) of group {group!r} changed"
            + (f" (versions differ from the stored run: {', '.join(bumped)})" if bumped else "")
            + ":\n  "
            + "\n  ".join(moved)
            + "\nIf the change is meant: python -m tests.golden.update "
            + group
            + ", then commit tests/golden/golden.json.",
            pytrace=False,
        )


def test_every_figure_has_a_stated_tolerance():
    from tests.golden.figures import tolerance

    for name in load()["figures"]:
        assert tolerance(name).why
