import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from caveswarm.errors import ConfigError
from caveswarm.navigation import (
    FIG8_GOAL,
    FIG8_START,
    SphereWorld,
    fig8_world,
    gradient_flow,
    navfunc,
    navfunc_grad,
    path_clearance,
)


def test_fig8_flow_reaches_goal_without_touching_obstacles():
    w = fig8_world()
    path, ok = gradient_flow(w, FIG8_START)
    assert ok
    assert np.linalg.norm(path[-1] - FIG8_GOAL) < 1e-3
    assert path_clearance(w, path) > 0.05  # FACTS.md: about 0.11
    length = np.linalg.norm(np.diff(path, axis=0), axis=1).sum()
    assert 1.4 < length < 1.6  # FACTS.md: about 1.47
    assert np.all(w.free(path))


def test_fig8_k1_gets_stuck():
    _, ok = gradient_flow(fig8_world(k=1.0), FIG8_START, max_steps=3000)
    assert not ok


def test_workspace_must_contain_obstacles():
    with pytest.raises(ConfigError, match="r0"):
        fig8_world(r0=0.95)


@settings(max_examples=50, deadline=None)
@given(st.floats(-0.9, 0.9), st.floats(-0.9, 0.9))
def test_analytic_gradient_matches_finite_differences(x, y):
    w = fig8_world()
    q = np.array([[x, y]])
    if not w.free(q)[0]:
        return
    eps = 1e-6
    num = np.array(
        [
            (navfunc(w, q + [eps, 0]) - navfunc(w, q - [eps, 0]))[0] / (2 * eps),
            (navfunc(w, q + [0, eps]) - navfunc(w, q - [0, eps]))[0] / (2 * eps),
        ]
    )
    assert np.allclose(navfunc_grad(w, q)[0], num, atol=1e-6, rtol=1e-4)


def test_navfunc_is_zero_at_goal_and_one_on_boundaries():
    w = fig8_world()
    assert navfunc(w, FIG8_GOAL[None])[0] == 0.0
    on_obstacle = w.centres[0] + [w.radii[0], 0.0]
    assert navfunc(w, on_obstacle[None])[0] == pytest.approx(1.0)
    assert navfunc(w, np.array([[1.0, 0.0]]))[0] == pytest.approx(1.0)


def test_works_in_3d():
    w = SphereWorld(goal=np.zeros(3), centres=[[0.4, 0, 0]], radii=[0.1], r0=1.0, k=4)
    _, ok = gradient_flow(w, [0.8, 0.05, 0.0])
    assert ok
