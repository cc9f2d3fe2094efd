"""The mesh check's compiled kernel (`physics.hop_check._arc_rays`) against numpy."""

import numpy as np

from caveswarm.physics.hop_check import _END_RAYS, _RING_COS_SIN, _arc_rays, _unit_grid
from caveswarm.physics.hop_plan import HopConfig, plan_hops_analytic

G_MARS = 3.711
R_ROBOT = 0.15


def _arc_rays_numpy(start, target, u, left, vx, vz, t, g, r, zone_m, tol_m, margin_m, grid,
                    ring, ends, reach):  # fmt: skip
    """The kernel's samples, needs and segments, as array expressions."""
    K, n = len(start), len(grid) + 2
    tt = np.maximum(t, 1e-9)
    s0 = np.maximum(np.hypot(vx, vz), 1e-9)
    s1 = np.maximum(np.hypot(vx, vz - g * t), 1e-9)
    frac = np.sort(
        np.column_stack([
            np.broadcast_to(grid, (K, n - 2)),
            np.clip(zone_m / (s0 * tt), 0.0, 0.5),
            1.0 - np.clip(zone_m / (s1 * tt), 0.0, 0.5),
        ]),
        axis=1,
    )  # fmt: skip
    v = np.column_stack([u[:, 0] * vx, u[:, 1] * vx, vz])
    tau = t[:, None] * frac
    pts = start[:, None, :] + v[:, None, :] * tau[:, :, None]
    pts[:, :, 2] -= 0.5 * g * tau**2
    d_end = np.minimum(
        np.linalg.norm(pts - start[:, None], axis=2), np.linalg.norm(pts - target[:, None], axis=2)
    )
    need = (r - tol_m) + (margin_m + tol_m) * np.clip(d_end / zone_m, 0.0, 1.0)
    chord = pts[:, 1:] - pts[:, :-1]
    up = np.cross(chord, left[:, None, :])
    up /= np.maximum(np.linalg.norm(up, axis=2), 1e-12)[..., None]
    off = ring[0][:, None, None, None] * left[None, :, None, :] + ring[1][:, None, None, None] * up
    ra = np.maximum(need[:, :-1], 0.0)[None, ..., None]
    rb = np.maximum(need[:, 1:], 0.0)[None, ..., None]
    seg_a = np.concatenate([
        pts[:, :-1].reshape(-1, 3),
        (off * ra + pts[None, :, :-1]).reshape(-1, 3),
        np.repeat(ends, len(reach), axis=0),
    ])  # fmt: skip
    seg_b = np.concatenate([
        pts[:, 1:].reshape(-1, 3),
        (off * rb + pts[None, :, 1:]).reshape(-1, 3),
        (ends[:, None, :] + reach[None, :, :]).reshape(-1, 3),
    ])  # fmt: skip
    return pts, need, seg_a, seg_b


def test_arc_rays_kernel_matches_numpy():
    rng = np.random.default_rng(7)
    K = 60
    start = np.column_stack([rng.uniform(0, 50, K), rng.uniform(-1, 1, K), np.full(K, R_ROBOT)])
    d = np.column_stack([rng.uniform(-30, 30, K), rng.uniform(-3, 3, K), rng.uniform(-1, 1, K)])
    d[:3, :2] = 0.0  # vertical hops: any horizontal direction
    d[3] = 0.0  # a zero-length hop: zero flight time
    target = start + d
    plan = plan_hops_analytic(start, target, G_MARS, ceiling_z=4.0)
    ok = plan.feasible
    R = np.hypot(d[ok, 0], d[ok, 1])
    u = np.zeros((ok.sum(), 3))
    u[:, 0] = np.where(R > 0, d[ok, 0] / np.where(R > 0, R, 1.0), 1.0)
    u[:, 1] = np.where(R > 0, d[ok, 1] / np.where(R > 0, R, 1.0), 0.0)
    left = np.column_stack([-u[:, 1], u[:, 0], np.zeros(len(u))])
    vx = np.hypot(plan.v0_vec[ok, 0], plan.v0_vec[ok, 1])
    cfg = HopConfig()
    args = (
        start[ok], target[ok], u, left, vx, plan.v0_vec[ok, 2], plan.t_flight_s[ok], G_MARS,
        R_ROBOT, cfg.contact_zone_m, cfg.contact_tol_m, cfg.margin_m, _unit_grid(cfg.n_samples - 2),
        _RING_COS_SIN, target[ok][:5], (R_ROBOT - cfg.contact_tol_m) * _END_RAYS,
    )  # fmt: skip
    assert ok.sum() > 40 and (plan.t_flight_s[ok] == 0).any()
    for got, want in zip(_arc_rays(*args), _arc_rays_numpy(*args), strict=True):
        assert got.shape == want.shape
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
