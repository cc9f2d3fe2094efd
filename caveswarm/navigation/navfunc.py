"""Rimon-Koditschek navigation function on sphere worlds, its analytic gradient and flow.

Source: E. Rimon and D. E. Koditschek, "Exact robot navigation using artificial potential
functions", IEEE Trans. Robotics and Automation 8(5), 1992; the paper's Figure 8 (FACTS.md).

    phi(q) = gamma / (gamma^k + beta)^(1/k)
    gamma  = |q - q_goal|^2
    beta   = beta_0 * prod_i beta_i,  beta_0 = r0^2 - |q - c0|^2,  beta_i = |q - c_i|^2 - r_i^2

phi is 0 at the goal and 1 on every boundary; for k large enough its only minimum in the free
space is the goal. Gradient (derived here; s = gamma^k + beta):

    grad phi = s^(-1/k - 1) * (beta grad gamma - (gamma / k) grad beta)

with grad gamma = 2 (q - q_goal), grad beta_0 = -2 (q - c0), grad beta_i = 2 (q - c_i).
Works in any dimension; lengths in the caller's units (metres in the cave, unitless in Fig 8).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from caveswarm.errors import ConfigError

#: Figure 8 of the paper (FACTS.md): four obstacles, start, goal; k = 4 and r0 = 1 reproduce it.
FIG8_CENTRES = np.array([[-0.2, -0.35], [0.4, 0.46], [0.43, -0.38], [-0.58, 0.44]])
FIG8_RADII = np.array([0.17, 0.19, 0.22, 0.24])
FIG8_START = np.array([0.6, 0.73])
FIG8_GOAL = np.array([-0.4, 0.0])


@dataclass(frozen=True)
class SphereWorld:
    """A ball workspace (centre ``c0``, radius ``r0``) with ball obstacles ``centres``/``radii``."""

    goal: np.ndarray
    centres: np.ndarray
    radii: np.ndarray
    r0: float = 1.0
    c0: np.ndarray | None = None
    k: float = 4.0

    def __post_init__(self) -> None:
        goal = np.asarray(self.goal, dtype=float)
        centres = np.asarray(self.centres, dtype=float).reshape(-1, goal.size)
        radii = np.asarray(self.radii, dtype=float).reshape(-1)
        c0 = np.zeros(goal.size) if self.c0 is None else np.asarray(self.c0, dtype=float)
        object.__setattr__(self, "goal", goal)
        object.__setattr__(self, "centres", centres)
        object.__setattr__(self, "radii", radii)
        object.__setattr__(self, "c0", c0)
        if len(centres) != len(radii):
            raise ConfigError("navigation.radii", len(radii), f"must be {len(centres)} radii")
        if not self.k >= 1.0:
            raise ConfigError("navigation.k", self.k, "must be >= 1")
        if np.any(radii <= 0):
            raise ConfigError("navigation.radii", radii.tolist(), "must all be > 0")
        outside = np.linalg.norm(centres - c0, axis=1) + radii > self.r0
        if np.any(outside):
            raise ConfigError(
                "navigation.r0",
                self.r0,
                f"must contain every obstacle (obstacles {np.flatnonzero(outside).tolist()}"
                " reach outside)",
            )

    def free(self, q: ArrayLike) -> np.ndarray:
        """True where q (N,d) is inside the workspace and outside every obstacle."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        b0, bi = _betas(self, q)
        return (b0 > 0) & np.all(bi > 0, axis=1)


def _betas(world: SphereWorld, q: np.ndarray):
    b0 = world.r0**2 - np.sum((q - world.c0) ** 2, axis=1)
    diff = q[:, None, :] - world.centres[None, :, :]
    bi = np.sum(diff**2, axis=2) - world.radii[None, :] ** 2
    return b0, bi


def navfunc(world: SphereWorld, q: ArrayLike) -> np.ndarray:
    """phi(q) (N,) for points q (N,d); 1 (clipped) outside the free space."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    gamma = np.sum((q - world.goal) ** 2, axis=1)
    b0, bi = _betas(world, q)
    beta = b0 * np.prod(bi, axis=1)
    free = (b0 > 0) & np.all(bi > 0, axis=1)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        phi = gamma / (gamma**world.k + np.maximum(beta, 0.0)) ** (1.0 / world.k)
    return np.where(free, np.minimum(phi, 1.0), 1.0)


def navfunc_grad(world: SphereWorld, q: ArrayLike) -> np.ndarray:
    """Analytic gradient of phi (N,d) at q (N,d) (formula in the module docstring)."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    k = world.k
    dg = 2.0 * (q - world.goal)
    gamma = np.sum((q - world.goal) ** 2, axis=1)
    b0, bi = _betas(world, q)
    n_obs = bi.shape[1]
    # prod_{j != i} beta_j without dividing (beta_j may be ~0 on a boundary).
    others = np.ones_like(bi)
    for i in range(n_obs):  # loop over obstacles (few), not robots
        others[:, i] = np.prod(np.delete(bi, i, axis=1), axis=1)
    prod_all = np.prod(bi, axis=1)
    beta = b0 * prod_all
    dbi = 2.0 * (q[:, None, :] - world.centres[None, :, :])
    dbeta = (-2.0 * (q - world.c0)) * prod_all[:, None] + b0[:, None] * np.sum(
        dbi * others[:, :, None], axis=1
    )
    s = gamma**k + beta
    with np.errstate(invalid="ignore", divide="ignore"):
        fac = s ** (-1.0 / k - 1.0)
    return fac[:, None] * (beta[:, None] * dg - (gamma / k)[:, None] * dbeta)


def gradient_flow(
    world: SphereWorld,
    start: ArrayLike,
    step: float = 0.002,
    tol: float = 1e-3,
    max_steps: int = 20_000,
) -> tuple[np.ndarray, bool]:
    """Follow the negative gradient from ``start`` with fixed-length steps (the robot's
    velocity is commanded along -grad phi, paper Figure 8; normalising it keeps the speed
    constant where phi is flat). Returns (path (M,d), reached_goal). Steps shrink to land on
    the goal, and are halved where a full step would leave the free space."""
    q = np.asarray(start, dtype=float).copy()
    path = [q.copy()]
    for _ in range(max_steps):
        to_goal = np.linalg.norm(q - world.goal)
        if to_goal <= tol:
            return np.array(path), True
        gr = navfunc_grad(world, q[None])[0]
        norm = np.linalg.norm(gr)
        if not np.isfinite(norm) or norm < 1e-14:
            break  # critical point that is not the goal: stuck
        h = min(step, to_goal)
        for _ in range(20):
            nxt = q - h * gr / norm
            if world.free(nxt[None])[0]:
                break
            h *= 0.5
        else:
            break
        q = nxt
        path.append(q.copy())
    return np.array(path), bool(np.linalg.norm(q - world.goal) <= tol)


def fig8_world(k: float = 4.0, r0: float = 1.0) -> SphereWorld:
    """The paper's Figure 8 sphere world (FACTS.md)."""
    return SphereWorld(goal=FIG8_GOAL, centres=FIG8_CENTRES, radii=FIG8_RADII, r0=r0, k=k)


def path_clearance(world: SphereWorld, path: np.ndarray) -> float:
    """Smallest distance from the path to any obstacle surface (same units as the world)."""
    d = np.linalg.norm(path[:, None, :] - world.centres[None], axis=2) - world.radii[None]
    return float(d.min()) if d.size else float("inf")


# ----------------------------------------------------------------------------- cave helper


def _merge_overlapping(c: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Replace overlapping discs by enclosing discs until all are disjoint (sphere worlds need
    disjoint obstacles). Conservative: the merged disc covers both."""
    c, r = c.copy(), r.copy()
    while len(r) > 1:
        d = np.linalg.norm(c[:, None] - c[None], axis=2)
        over = (d < r[:, None] + r[None]) & ~np.eye(len(r), dtype=bool)
        if not over.any():
            break
        i, j = np.argwhere(over)[0]
        dij = d[i, j]
        if dij + r[j] <= r[i]:
            new_c, new_r = c[i], r[i]
        elif dij + r[i] <= r[j]:
            new_c, new_r = c[j], r[j]
        else:
            new_r = 0.5 * (dij + r[i] + r[j])
            new_c = c[i] + (c[j] - c[i]) / dij * (new_r - r[i])
        keep = np.ones(len(r), dtype=bool)
        keep[[i, j]] = False
        c = np.vstack([c[keep], new_c[None]])
        r = np.append(r[keep], new_r)
    return c, r


def _segment_clear(a: np.ndarray, b: np.ndarray, c: np.ndarray, r: np.ndarray) -> np.ndarray:
    """For segments a (M,2) -> b (M,2): True where no disc (c, r) is touched."""
    if len(r) == 0:
        return np.ones(len(a), dtype=bool)
    ab = b - a
    L2 = np.maximum(np.sum(ab**2, axis=1), 1e-18)
    t = np.clip(np.einsum("mnd,md->mn", c[None] - a[:, None], ab) / L2[:, None], 0.0, 1.0)
    closest = a[:, None] + t[:, :, None] * ab[:, None]
    return np.all(np.linalg.norm(closest - c[None], axis=2) > r[None], axis=1)


def _local_flow(p, q, cen, rad, grow):
    """Navigation-function path p -> q in a small disc around their midpoint (scaled to the
    unit disc). Obstacles straddling the disc edge shrink the disc when p and q stay inside,
    otherwise the disc grows to contain them. Returns the path (M,2) or None."""
    c0 = 0.5 * (p + q)
    r_need = 0.5 * np.linalg.norm(q - p) + 0.02
    r0 = grow * r_need
    if len(rad):
        dc = np.linalg.norm(cen - c0, axis=1)
        for _ in range(len(rad) + 1):
            straddle = (dc - rad < r0) & (dc + rad > r0)
            if not straddle.any():
                break
            near_edge = float(np.min(dc[straddle] - rad[straddle])) - 1e-3
            if near_edge >= r_need:
                r0 = near_edge
            else:
                r0 = float(np.max(dc[straddle] + rad[straddle])) + 1e-3
        inside = dc + rad < r0
        cen, rad = cen[inside], rad[inside]
    for k in (4.0, 8.0, 16.0, 32.0):
        world = SphereWorld(goal=(q - c0) / r0, centres=(cen - c0) / r0, radii=rad / r0, k=k)
        path, ok = gradient_flow(world, (p - c0) / r0, step=min(0.005, 0.02 / r0), tol=1e-3)
        if ok:
            out = path * r0 + c0
            out[-1] = q
            return out
    return None


def boulder_hop_targets(
    cave,
    start: ArrayLike,
    goal: ArrayLike,
    radius_m: float = 0.15,
    margin_m: float = 0.10,
    max_hop_m: float = 5.0,
    step_m: float = 1.5,
) -> np.ndarray:
    """Hop targets (M,3) that lead from ``start`` to ``goal`` (robot centres, m) around the
    cave's boulders in plan view, ending at ``goal``.

    Boulders (``cave.boulders`` x, y, z, R) become plan discs at the robot's height, inflated
    by the robot radius and margin (sqrt((R + r + margin)^2 - dz^2)); overlapping discs are
    merged into enclosing ones. Sub-goals every ``step_m`` on the straight line (pushed out of
    any disc) are joined by Rimon-Koditschek flows in small local sphere worlds (a disc about
    1.6 times the sub-step, so the path keeps to a band around the straight line; k = 4,
    doubled up to 32 where a flow stalls). The path is cut greedily into the longest chords of
    at most ``max_hop_m`` that miss every disc. Walls are not in the sphere worlds: the hop
    planner checks each hop against the mesh. Targets are dropped onto the floor
    (``floor_z + r``). Raises ConfigError if start or goal is inside an inflated boulder or a
    flow cannot reach its sub-goal.
    """
    a = np.asarray(start, dtype=float).reshape(3)
    b = np.asarray(goal, dtype=float).reshape(3)
    zc = 0.5 * (a[2] + b[2])
    bl = np.asarray(getattr(cave, "boulders", np.zeros((0, 4))), dtype=float).reshape(-1, 4)
    reach = (radius_m + margin_m + bl[:, 3]) ** 2 - (zc - bl[:, 2]) ** 2
    bl_r = np.sqrt(np.maximum(reach, 0.0))
    # Only boulders near the straight line matter: the path stays within a few sub-steps.
    near = (reach > 0) & _touches(a[:2], b[:2], bl[:, :2], bl_r + 2.0 * step_m)
    cen, rad = _merge_overlapping(bl[near, :2], bl_r[near])
    for name, p in (("start", a), ("goal", b)):
        if len(rad) and np.any(np.linalg.norm(cen - p[:2], axis=1) <= rad):
            raise ConfigError(name, p.tolist(), "must not be inside a boulder (plus clearance)")
    n_sub = max(1, int(np.ceil(np.linalg.norm(b[:2] - a[:2]) / step_m)))
    subs = a[:2] + (b[:2] - a[:2]) * np.linspace(0.0, 1.0, n_sub + 1)[:, None]
    for j in range(1, n_sub):  # push interior sub-goals out of discs
        if len(rad):
            d = np.linalg.norm(cen - subs[j], axis=1)
            for m in np.flatnonzero(d <= rad):
                away = subs[j] - cen[m]
                nrm = np.linalg.norm(away)
                away = away / nrm if nrm > 0 else np.array([0.0, 1.0])
                subs[j] = cen[m] + away * (rad[m] + 0.05)
    pieces = []
    for j in range(n_sub):
        piece = _local_flow(subs[j], subs[j + 1], cen, rad, grow=1.6)
        if piece is None:
            raise ConfigError("goal", b.tolist(), "navigation flow did not reach it")
        pieces.append(piece if j == 0 else piece[1:])
    path = np.vstack(pieces)
    # Greedy cut: from the current vertex, the farthest later vertex within max_hop_m whose
    # chord misses every disc (the next vertex always qualifies: flow steps are tiny).
    targets = []
    i = 0
    n = len(path)
    while i < n - 1:
        j = np.arange(i + 1, n)
        within = np.linalg.norm(path[j] - path[i], axis=1) <= max_hop_m
        clear = _segment_clear(np.repeat(path[i : i + 1], len(j), 0), path[j], cen, rad)
        good = j[within & clear]
        nxt = int(good.max()) if good.size else i + 1
        targets.append(path[nxt])
        i = nxt
    xy = np.array(targets)
    z = np.asarray(cave.floor_z(xy), dtype=float) + radius_m
    z[-1] = b[2]
    return np.column_stack([xy, z])


def _touches(a: np.ndarray, b: np.ndarray, c: np.ndarray, r: np.ndarray) -> np.ndarray:
    """True (B,) where disc (c, r) touches the single segment a -> b (2D)."""
    ab = b - a
    L2 = max(float(ab @ ab), 1e-18)
    t = np.clip((c - a) @ ab / L2, 0.0, 1.0)
    return np.linalg.norm(a + t[:, None] * ab - c, axis=1) < r
