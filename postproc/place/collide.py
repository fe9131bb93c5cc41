"""Collisions of a placed part: the cell's obstacles against the robot and the tool at a candidate
placement, with the queries of ``postproc.collision``.

A placement moves the obstacles of the part frame (``frame = "part"``: the part, its fixture) and
leaves those of the base frame (table, walls) where they are. Preparing a collision model builds
distance fields for the meshes, which is far too slow to repeat per candidate, so two models are
prepared once: one with the base-frame obstacles where they are, one with the part-frame obstacles
in the part frame itself (``base_T_wobj = I``). A query at placement ``T`` then takes the capsules
of the robot and the tool in the base frame (``query.capsule_ends``) and asks the first model
directly and the second with the capsules moved by ``T⁻¹`` (``query.capsule_clearance``): the same
distances as a model prepared at ``T``. Every capsule is checked (robot links, tool bodies, the
cutter, which may touch the part and nothing else), clearance ≤ 0 (distance minus the obstacle's
margin) is a collision.

The part-frame obstacles also give the part's own extent: ``corners`` (the vertices of their
convex hull, in the part frame) for the keep-out around the robot base and the table height.
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from postproc.cl.toolpath import ToolPath
from postproc.collision import sweep
from postproc.collision.model import CollisionModel, cutter_from_toolpath, prepare
from postproc.collision.query import capsule_clearance, capsule_ends
from postproc.collision.setup import CollisionSetup, Obstacle
from postproc.errors import PostprocWarning
from postproc.robot.model import Cell

F64 = NDArray[np.float64]
#: m, the first sweep step of the moves from and to home (``sweep_joint_moves``): coarse enough to be
#: cheap, fine enough that most moves are decided by it
FIRST_STEP = 0.05


@dataclass(frozen=True)
class PlacedCollision:
    """``base``: the model of the base-frame obstacles (None: none), ``part``: of the part-frame
    obstacles prepared in the part frame (None: none); ``names``: every obstacle, base ones first
    (the ``obstacle`` indices of ``Hits``); ``frames``: "base" or "part" for each; ``parts``: the
    names of the robot and tool capsules."""

    base: CollisionModel | None
    part: CollisionModel | None
    names: tuple[str, ...]
    frames: tuple[str, ...]
    parts: tuple[str, ...]

    @property
    def models(self) -> list[tuple[str, CollisionModel]]:
        return [(f, m) for f, m in (("base", self.base), ("part", self.part)) if m is not None]


@dataclass(frozen=True)
class Hits:
    """Per pose ``(n,)``: ``collides``, the ``obstacle`` hit (index into ``PlacedCollision.names``,
    −1 none) and the robot or tool ``part`` that hits it (into ``PlacedCollision.parts``)."""

    collides: NDArray[np.bool_]
    obstacle: NDArray[np.int16]
    part: NDArray[np.int16]

    def counts(self, pc: PlacedCollision) -> dict[str, int]:
        """``{"bracket / fixture": poses, ...}``, the pairs that collide, most frequent first."""
        out: dict[str, int] = {}
        for o, p in zip(
            self.obstacle[self.collides].tolist(), self.part[self.collides].tolist(), strict=True
        ):
            key = f"{pc.parts[p] if p >= 0 else '?'} / {pc.names[o] if o >= 0 else '?'}"
            out[key] = out.get(key, 0) + 1
        return dict(sorted(out.items(), key=lambda kv: -kv[1]))


def part_corners(setup: CollisionSetup | None) -> F64:
    """``(K, 3)`` m, points of the part-frame obstacles in the part frame whose convex hull holds
    them all (box corners; a mesh's convex hull vertices): the lowest of them after any rotation is
    the part's lowest point, the nearest to an axis bounds its distance. ``(0, 3)`` without any."""
    pts: list[F64] = []
    if setup is None:
        return np.zeros((0, 3))
    unit = np.array([[i, j, k] for i in (-0.5, 0.5) for j in (-0.5, 0.5) for k in (-0.5, 0.5)])
    for o in setup.obstacles:
        if o.frame != "part":
            continue
        if o.size is not None:
            local = unit * np.asarray(o.size)
        else:
            local = _hull_points(np.asarray(o.vertices, dtype=float))
        pose = np.asarray(o.pose, dtype=float)
        pts.append(local @ pose[:3, :3].T + pose[:3, 3])
    return np.concatenate(pts) if pts else np.zeros((0, 3))


def _hull_points(v: F64) -> F64:
    from scipy.spatial import ConvexHull, QhullError

    try:
        return np.asarray(v[ConvexHull(v).vertices])
    except (QhullError, ValueError):  # flat or tiny: every vertex
        return v


def prepare_collision(cell: Cell, toolpath: ToolPath) -> PlacedCollision | None:
    """The two models of ``cell``'s obstacles (module docstring), or None when the cell has no
    obstacles or its collision model is disabled; a robot without capsules warns and gives None."""
    setup = cell.collision
    if setup is None or not setup.enabled or not setup.obstacles:
        return None
    base_obs = tuple(o for o in setup.obstacles if o.frame == "base")
    part_obs = tuple(o for o in setup.obstacles if o.frame == "part")
    cutter = cutter_from_toolpath(toolpath)

    def model(obstacles: tuple[Obstacle, ...], base_T_wobj: F64) -> CollisionModel | None:
        if not obstacles:
            return None
        sub = dataclasses.replace(
            cell, base_T_wobj=base_T_wobj, collision=dataclasses.replace(setup, obstacles=obstacles)
        )
        return prepare(sub, cutter)

    try:
        base = model(base_obs, np.asarray(cell.base_T_wobj))
        part = model(part_obs, np.eye(4))
    except ValueError as err:  # a robot without collision capsules
        warnings.warn(f"placement: obstacles not checked: {err}", PostprocWarning, stacklevel=2)
        return None
    some = base if base is not None else part
    assert some is not None
    names = tuple(o.name for o in base_obs) + tuple(o.name for o in part_obs)
    # the models order their obstacles boxes first: map their indices to ours
    return PlacedCollision(
        base=base,
        part=part,
        names=names,
        frames=("base",) * len(base_obs) + ("part",) * len(part_obs),
        parts=some.part_names,
    )


def check(pc: PlacedCollision, q: F64, base_T_wobj: F64) -> Hits:
    """``q (n, 6)`` controller values (NaN rows: not checked) at placement ``base_T_wobj`` ->
    ``Hits (n,)``: does any capsule of the robot or the tool collide with any obstacle."""
    best, obstacle, part = _clearance(pc, pc.models, q, base_T_wobj, 0.0)
    return Hits(np.asarray(best <= 0), obstacle, part)


def _clearance(
    pc: PlacedCollision,
    models: list[tuple[str, CollisionModel]],
    q: F64,
    base_T_wobj: F64,
    exact_below: float,
) -> tuple[F64, NDArray[np.int16], NDArray[np.int16]]:
    """``q (n, 6)`` (NaN rows: not checked) -> per pose ``(n,)`` a lower bound of the smallest
    clearance over ``models`` at ``base_T_wobj`` (+inf: none near; resolved below ``exact_below``
    m, ``capsule_clearance``), the obstacle (into ``pc.names``) and the capsule (into ``pc.parts``)
    that give it (−1: none)."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    n = q.shape[0]
    best = np.full(n, np.inf)
    obstacle = np.full(n, -1, np.int16)
    part = np.full(n, -1, np.int16)
    ok = np.flatnonzero(np.isfinite(q).all(axis=1))
    if ok.size == 0:
        return best, obstacle, part
    wobj_T_base = np.linalg.inv(base_T_wobj)
    for frame, model in models:
        for caps in model.groups.values():
            K = len(caps)
            if K == 0:
                continue
            A, B = capsule_ends(model, q[ok], caps)  # (m, K, 3) base frame
            if frame == "part":
                A = A @ wobj_T_base[:3, :3].T + wobj_T_base[:3, 3]
                B = B @ wobj_T_base[:3, :3].T + wobj_T_base[:3, 3]
            c, o, _, _ = capsule_clearance(
                model.env,
                A.reshape(-1, 3),
                B.reshape(-1, 3),
                np.tile(caps.radius, ok.size),
                np.tile(caps.part_ok, ok.size),
                exact_below=exact_below,
            )
            c, o = c.reshape(ok.size, K), o.reshape(ok.size, K)
            k = np.argmin(c, axis=1)
            rows = np.arange(ok.size)
            cmin = c[rows, k]
            better = cmin < best[ok]
            sel = ok[better]
            best[sel] = cmin[better]
            obstacle[sel] = np.where(o[rows, k][better] >= 0, _ours(pc, frame, model, o[rows, k][better]), -1)
            part[sel] = caps.index[k][better]
    return best, obstacle, part


def sweep_joint_moves(pc: PlacedCollision, qa: F64, qb: F64, base_T_wobj: F64) -> tuple[F64, Hits]:
    """The joint-linear moves ``qa → qb (N, 6)`` rad at placement ``base_T_wobj`` -> per move
    ``(N,)`` a lower bound of the smallest clearance along it from every obstacle (≤ 0: it may
    touch) and its ``Hits`` (the pair at the worst sample), swept as the motion checker sweeps them
    (``collision.sweep``) but with the obstacles' smallest margin as the step
    (``sweep.default_step``), not 1 mm: a bound that is positive here is positive there too; a move
    may be refused here that passes by less than half that margin there.

    Each model is swept at ``FIRST_STEP`` first, which decides most moves: a positive bound is
    clear, a sample at or below 0 touches; only the rest are swept again at the fine step."""
    a = np.atleast_2d(np.asarray(qa, dtype=float))
    b = np.atleast_2d(np.asarray(qb, dtype=float))
    n = a.shape[0]
    best = np.full(n, np.inf)
    obstacle = np.full(n, -1, np.int16)
    part = np.full(n, -1, np.int16)
    for frame, model in pc.models:
        fine = sweep.default_step(model)
        first = max(FIRST_STEP, fine)
        c, o, p = _swept(pc, frame, model, a, b, base_T_wobj, first)
        open_ = np.flatnonzero((c <= 0) & (c + 0.5 * first > 0))  # neither clear nor touching
        if open_.size and first > fine:
            c2, o2, p2 = _swept(pc, frame, model, a[open_], b[open_], base_T_wobj, fine)
            c[open_], o[open_], p[open_] = c2, o2, p2
        better = c < best
        best[better], obstacle[better], part[better] = c[better], o[better], p[better]
    return best, Hits(np.asarray(best <= 0), obstacle, part)


def _swept(
    pc: PlacedCollision, frame: str, model: CollisionModel, a: F64, b: F64, base_T_wobj: F64, step: float
) -> tuple[F64, NDArray[np.int16], NDArray[np.int16]]:
    """One model's sweep of the moves ``a → b (N, 6)`` at ``step`` m -> per move the clearance
    bound, the obstacle (into ``pc.names``) and the capsule (into ``pc.parts``) at the worst
    sample. The base-frame model by ``sweep.check_joint_moves`` itself; the part-frame one, whose
    capsules move by ``T⁻¹`` (module docstring), on the same joint-linear samples
    (``sweep.joint_move_samples``), each sample's clearance less half the step."""
    if frame == "base":
        sw = sweep.check_joint_moves(model, a, b, step)
        o = np.where(sw.obstacle >= 0, _ours(pc, frame, model, np.maximum(sw.obstacle, 0)), -1)
        return sw.clearance.copy(), o.astype(np.int16), sw.part.copy()
    n = a.shape[0]
    cnt = sweep.joint_move_samples(model, a, b, step)
    owner = np.repeat(np.arange(n), cnt)
    start = np.cumsum(cnt) - cnt
    t = (np.arange(int(cnt.sum())) - start[owner]) / (cnt[owner] - 1)
    q = a[owner] + t[:, None] * (b - a)[owner]
    cs, os_, ps = _clearance(pc, [(frame, model)], q, base_T_wobj, step)
    at = np.array(  # the worst sample of each move (N is 2 here)
        [start[i] + int(np.argmin(cs[start[i] : start[i] + cnt[i]])) for i in range(n)], dtype=np.int64
    )
    return cs[at] - 0.5 * step, os_[at], ps[at]


def _ours(
    pc: PlacedCollision, frame: str, model: CollisionModel, idx: NDArray[np.int16]
) -> NDArray[np.int16]:
    """A model's obstacle indices (its own order) -> indices into ``pc.names``."""
    first = 0 if frame == "base" else pc.frames.index("part")
    lookup = np.array([pc.names.index(n, first) for n in model.env.names], dtype=np.int16)
    return np.asarray(lookup[idx.astype(np.int64)], dtype=np.int16)
