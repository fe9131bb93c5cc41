"""The prepared collision model of a cell: capsules of the robot and the tool, and the obstacles.

``prepare(cell, cutter=None) -> CollisionModel`` runs once per cell (and tool): it turns the robot's
capsules, the tool bodies and the cutter into capsules grouped by what they depend on, places the
obstacles in the robot base frame and builds a distance field for each mesh. The groups:

* ``static``: capsules of the robot's base, which never moves: checked once per query;
* ``axis``: capsules on the tool axis (cutter, shank, holder, a coaxial spindle): the same for every
  γ and branch of a CL point, checked once per point;
* ``flange``: capsules fixed to the flange (the flange itself, an offset spindle, the bracket):
  the same for all 8 branches of a (point, γ), checked once per pose;
* ``arm``: links base..A3 and the wrist capsules that a half turn about their link's z axis maps
  onto themselves: the same for a pose and its wrist-flipped twin, checked once per arm solution;
* ``branch``: any other wrist capsule, checked per branch.

Boxes (a tool body, an obstacle) are covered by capsules side by side (``box_capsules``); a
cylinder is enclosed by the capsule on its axis with its radius. All of it encloses the solids
(never smaller), which keeps the check on the safe side.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from postproc.collision.broad import UnionBound, build_union
from postproc.collision.field import DistanceField
from postproc.collision.fieldcache import cached_field
from postproc.collision.geometry import point_box_distance
from postproc.collision.setup import CollisionSetup, Obstacle, ToolBody
from postproc.robot.capsules import LinkCapsules
from postproc.robot.model import Cell, Robot
from postproc.threads import configured_threads

Array = NDArray[np.float64]
TCP = 7  # frame index of capsules given in the tcp frame
UNION_SPACING = 0.04  # m, the broad phase's grid
UNION_BAND = 0.6  # m, how far around the obstacles it reaches
GROUPS = ("static", "axis", "flange", "arm", "branch")


@dataclass(frozen=True)
class Capsules:
    """``frame (K,)`` 0..6 link frames of ``postproc.robot.links`` or ``TCP``, ``a, b (K, 3)`` m in
    that frame, ``radius (K,)`` m, ``part_ok (K,)`` may touch the part (the cutter's flutes), ``index
    (K,)`` into ``CollisionModel.part_names``. A joint step Δq moves every point of capsule k by at
    most ``Σ_i |Δq_i| · lever[k, i]`` (the sweeps' sampling)."""

    frame: NDArray[np.int64]
    a: Array
    b: Array
    radius: Array
    part_ok: NDArray[np.bool_]
    index: NDArray[np.int64]
    lever: Array  # (K, 6) m: bound of the distance of the segment from joint axis i (0 if not moved)

    def __len__(self) -> int:
        return int(self.frame.size)


@dataclass(frozen=True)
class Environment:
    """Obstacles in the robot base frame. Boxes: ``box_T_base (nb, 4, 4)``, ``box_half (nb, 3)``.
    Meshes: ``mesh_T_base (nm, 4, 4)`` and their ``fields``. Per obstacle (boxes first, then
    meshes, as in ``names``): ``margin (n,)`` m and ``part (n,)`` (the part being cut). ``union``:
    the broad phase (``postproc.collision.broad``)."""

    box_T_base: Array
    box_half: Array
    mesh_T_base: Array
    fields: tuple[DistanceField, ...]
    margin: Array
    part: NDArray[np.bool_]
    names: tuple[str, ...]
    union: UnionBound | None = None  # broad phase over every obstacle
    union_no_part: UnionBound | None = None  # ... over all but the part (for the cutter)

    @property
    def n_boxes(self) -> int:
        return int(self.box_half.shape[0])

    def __len__(self) -> int:
        return len(self.names)


@dataclass(frozen=True)
class CollisionModel:
    """Everything a query needs. ``groups[g]`` for g in ``GROUPS``; ``part_names`` label the robot
    and tool capsules ("lower arm", "spindle body", "cutter"); ``reach (6,)`` m: a bound of the
    distance of any capsule's segment from each joint axis (the sweep's sampling)."""

    robot: Robot
    flange_T_tcp: Array
    groups: dict[str, Capsules]
    part_names: tuple[str, ...]
    env: Environment
    resolution: float
    reach: Array
    enabled: bool = True


def box_capsules(pose: Array, size: Array) -> tuple[Array, Array, Array]:
    """Capsules side by side that together enclose a box (``pose (4, 4)`` centre and axes, ``size
    (3,)`` edge lengths): along its longest edge, spread over its middle edge, each radius the
    half-diagonal of its strip. -> ``a, b (n, 3)``, ``radius (n,)`` in the pose's parent frame."""
    order = np.argsort(size)[::-1]
    L, Mi, S = size[order]
    n = max(1, int(np.ceil(Mi / max(S, 1e-9))))
    r = float(np.hypot(Mi / (2 * n), S / 2))
    offs = (np.arange(n) + 0.5) / n * Mi - Mi / 2
    a = np.zeros((n, 3))
    a[:, order[1]] = offs
    b = a.copy()
    a[:, order[0]] = -L / 2
    b[:, order[0]] = L / 2
    R, t = pose[:3, :3], pose[:3, 3]
    return a @ R.T + t, b @ R.T + t, np.full(n, r)


def _flip_invariant(link: int, a: Array, b: Array) -> bool:
    """A wrist capsule that a half turn about its link's z axis maps onto itself."""
    if link <= 3:
        return True
    if link == 6:
        return False
    flip = np.array([-1.0, -1.0, 1.0])
    return bool(
        np.allclose(a * flip, a, atol=1e-9)
        and np.allclose(b * flip, b, atol=1e-9)
        or np.allclose(a * flip, b, atol=1e-9)
    )


def cutter_from_toolpath(toolpath: object) -> tuple[float, float] | None:
    """``(diameter, flute length)`` m of the first TLDATA / CUTTER of a ToolPath, or None. TLDATA/MILL
    gives D and L (its 1st and 3rd values); CUTTER gives d and its 7th value h when it is positive."""
    for ev in getattr(toolpath, "events", ()):
        if ev.kind != "tool_data":
            continue
        v = [float(x) for x in ev.data.get("values", [])]
        kind = ev.data.get("type", "")
        if kind == "MILL" and len(v) >= 3 and v[0] > 0 and v[2] > 0:
            return v[0] / 1e3, v[2] / 1e3
        if kind == "CUTTER" and v and v[0] > 0:
            length = v[6] if len(v) >= 7 and v[6] > 0 else 3.0 * v[0]
            return v[0] / 1e3, length / 1e3
    return None


def prepare(
    cell: Cell, cutter: tuple[float, float] | None = None, band: float = 0.2, coarse_band: float = 0.8
) -> CollisionModel:
    """The collision model of ``cell``. ``cutter``: ``(diameter, flute length)`` m (e.g.
    ``cutter_from_toolpath``); the cell's ``tool.cutter_*`` keys win. ``band`` m: how far around
    each mesh its distance field reaches at the cell's resolution, ``coarse_band`` m: how far a
    second field at 4× the spacing reaches (beyond it the bounding box bounds the distance).
    Raises ``ValueError`` for a robot without capsules or a too fine grid."""
    setup = cell.collision or CollisionSetup()
    caps: LinkCapsules | None = setup.capsules or cell.robot.capsules
    if caps is None:
        raise ValueError(
            f"robot {cell.robot.name!r} has no collision capsules: give [[collision.capsules]] in the cell"
        )
    names: list[str] = []
    rows: dict[str, list[tuple[int, Array, Array, float, bool]]] = {g: [] for g in GROUPS}
    index: dict[str, list[int]] = {g: [] for g in GROUPS}

    def add(group: str, frame: int, a: Array, b: Array, r: float, name: str, part_ok: bool = False) -> None:
        if name not in names:
            names.append(name)
        rows[group].append((frame, np.asarray(a, float), np.asarray(b, float), float(r), part_ok))
        index[group].append(names.index(name))

    for k in range(len(caps)):
        link = int(caps.link[k])
        if link == 6:
            group = "flange"
        elif link == 0:
            group = "static"
        else:
            group = "arm" if _flip_invariant(link, caps.a[k], caps.b[k]) else "branch"
        add(group, link, caps.a[k], caps.b[k], float(caps.radius[k]), caps.names[k])
    cd, cl = setup.cutter_diameter, setup.cutter_length
    if cd <= 0 and cutter is not None:
        cd, cl = cutter
    if cd > 0:
        add("axis", TCP, np.zeros(3), np.array([0.0, 0.0, -cl]), cd / 2, "cutter", part_ok=True)
    for body in setup.bodies:
        _add_body(add, body)
    groups = {}
    ft = np.asarray(cell.flange_T_tcp, dtype=float)
    for g in GROUPS:
        rr = rows[g]
        frame = np.array([x[0] for x in rr], dtype=np.int64)
        a = np.array([x[1] for x in rr]).reshape(-1, 3)
        b = np.array([x[2] for x in rr]).reshape(-1, 3)
        lever = _levers(cell.robot, frame, a, b, ft)
        groups[g] = Capsules(
            frame=frame,
            a=a,
            b=b,
            radius=np.array([x[3] for x in rr], dtype=float),
            part_ok=np.array([x[4] for x in rr], dtype=bool),
            index=np.array(index[g], dtype=np.int64),
            lever=lever,
        )
    env = _environment(cell, setup, band, coarse_band)
    return CollisionModel(
        robot=cell.robot,
        flange_T_tcp=np.asarray(cell.flange_T_tcp, dtype=float),
        groups=groups,
        part_names=tuple(names),
        env=env,
        resolution=setup.resolution,
        reach=np.max([c.lever.max(axis=0) for c in groups.values() if len(c)], axis=0),
        enabled=setup.enabled,
    )


def with_cutter(model: CollisionModel, cutter: tuple[float, float] | None) -> CollisionModel:
    """The same model with another cutter ``(diameter, flute length)`` m (a tool change in the CL
    file): only the cutter's capsule changes, the prepared obstacles are shared. None: no cutter."""
    axis = model.groups["axis"]
    cut = "cutter" in model.part_names
    keep = np.ones(len(axis), dtype=bool)
    if cut:
        keep = axis.index != model.part_names.index("cutter")
    names = model.part_names if cut else model.part_names + ("cutter",)
    frame, a, b, r, ok, idx = (
        axis.frame[keep],
        axis.a[keep],
        axis.b[keep],
        axis.radius[keep],
        axis.part_ok[keep],
        axis.index[keep],
    )
    if cutter is not None:
        d, length = cutter
        if not (d > 0 and length > 0):
            raise ValueError(f"a cutter needs a positive diameter and length, got {cutter}")
        frame = np.r_[TCP, frame]
        a = np.vstack([np.zeros(3), a])
        b = np.vstack([[0.0, 0.0, -length], b])
        r = np.r_[d / 2, r]
        ok = np.r_[True, ok]
        idx = np.r_[names.index("cutter"), idx]
    lever = _levers(model.robot, frame, a, b, model.flange_T_tcp)
    groups = dict(model.groups)
    groups["axis"] = Capsules(frame=frame, a=a, b=b, radius=r, part_ok=ok, index=idx, lever=lever)
    reach = np.max([c.lever.max(axis=0) for c in groups.values() if len(c)], axis=0)
    return dataclasses.replace(model, groups=groups, part_names=names, reach=reach)


def _add_body(fn: Callable[..., None], body: ToolBody) -> None:
    frame = TCP if body.frame == "tcp" else 6
    if body.shape == "cylinder":
        on_axis = (
            frame == TCP and np.allclose(body.a[:2], 0, atol=1e-9) and np.allclose(body.b[:2], 0, atol=1e-9)
        )
        fn("axis" if on_axis else "flange", frame, body.a, body.b, body.radius, body.name)
        return
    a, b, r = box_capsules(body.pose, body.size)
    for k in range(a.shape[0]):
        fn("flange", frame, a[k], b[k], float(r[k]), body.name)


def _environment(cell: Cell, setup: CollisionSetup, band: float, coarse_band: float) -> Environment:
    boxes = [o for o in setup.obstacles if o.size is not None]
    meshes = [o for o in setup.obstacles if o.size is None]

    def base_T(o: Obstacle) -> Array:
        pose = np.asarray(o.pose, dtype=np.float64)
        return np.asarray(cell.base_T_wobj @ pose) if o.frame == "part" else pose

    box_T_base = np.array([np.linalg.inv(base_T(o)) for o in boxes]).reshape(-1, 4, 4)
    box_half = np.array([np.asarray(o.size) / 2 for o in boxes]).reshape(-1, 3)
    mesh_T_base = np.array([np.linalg.inv(base_T(o)) for o in meshes]).reshape(-1, 4, 4)

    def field_of(o: Obstacle) -> DistanceField:
        return cached_field(_arr(o.vertices), _arr(o.faces), setup.resolution, band, coarse_band=coarse_band)

    # one mesh per worker thread (the distance transform releases the GIL; memory: one field's
    # scratch per worker, about 20 bytes a node)
    workers = min(configured_threads(), len(meshes))
    if workers > 1:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            fields = tuple(pool.map(field_of, meshes))
    else:
        fields = tuple(field_of(o) for o in meshes)
    ordered = boxes + meshes
    margin = np.array([o.margin for o in ordered], dtype=float)
    part = np.array([o.part for o in ordered], dtype=bool)
    bounds: list[Callable[[Array], Array]] = []
    corners: list[Array] = []
    unit = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], dtype=float)
    for j in range(len(boxes)):
        bounds.append(_box_bound(box_T_base[j], box_half[j]))
        corners.append(_to_base(box_T_base[j], (2 * unit - 1) * box_half[j]))
    for j, f in enumerate(fields):
        bounds.append(_mesh_bound(mesh_T_base[j], f))
        corners.append(_to_base(mesh_T_base[j], f.lo + unit * (f.hi - f.lo)))
    union = union_no_part = None
    if bounds:
        allc = np.concatenate(corners)
        union = build_union(bounds, margin, allc.min(0), allc.max(0), UNION_SPACING, UNION_BAND)
        keep = np.flatnonzero(~part)
        if keep.size == len(bounds):
            union_no_part = union
        elif keep.size:
            sub = np.concatenate([corners[j] for j in keep])
            union_no_part = build_union(
                [bounds[j] for j in keep], margin[keep], sub.min(0), sub.max(0), UNION_SPACING, UNION_BAND
            )
    return Environment(
        box_T_base=box_T_base,
        box_half=box_half,
        mesh_T_base=mesh_T_base,
        fields=fields,
        margin=margin,
        part=part,
        names=tuple(o.name for o in ordered),
        union=union,
        union_no_part=union_no_part,
    )


def _arr(x: NDArray[Any] | None) -> NDArray[Any]:
    if x is None:
        raise ValueError("a mesh obstacle without vertices or faces")
    return x


def _box_bound(T: Array, half: Array) -> Callable[[Array], Array]:
    def bound(x: Array) -> Array:
        return point_box_distance(x @ T[:3, :3].T + T[:3, 3], half)

    return bound


def _mesh_bound(T: Array, f: DistanceField) -> Callable[[Array], Array]:
    def bound(x: Array) -> Array:
        return f.lower_bound(x @ T[:3, :3].T + T[:3, 3])

    return bound


def _to_base(obj_T_base: Array, pts: Array) -> Array:
    T = np.linalg.inv(obj_T_base)
    return np.asarray(pts @ T[:3, :3].T + T[:3, 3])


def _hops(robot: Robot) -> Array:
    """``(7,)`` m: distance from the origin of frame k−1 to that of frame k (frame 6 = flange)."""
    p = robot.opw
    return np.array([0.0, 0.0, np.hypot(np.hypot(p.a1, p.b), p.c1), p.c2, np.hypot(p.a2, p.c3), 0.0, p.c4])


def _levers(robot: Robot, frame: NDArray[np.int64], a: Array, b: Array, flange_T_tcp: Array) -> Array:
    """``(K, 6)`` bounds of the distance of each capsule's segment from joint axis i (the axis passes
    through the origin of link frame i; chain lengths by the triangle inequality)."""
    hop = _hops(robot)
    K = frame.size
    lever = np.zeros((K, 6))
    for k in range(K):
        f = int(frame[k])
        ends = np.stack([a[k], b[k]])
        if f == TCP:
            ends = ends @ flange_T_tcp[:3, :3].T + flange_T_tcp[:3, 3]
            f = 6
        local = float(np.linalg.norm(ends, axis=1).max())
        for i in range(1, 7):  # joint i turns frames i..6
            if f >= i:
                lever[k, i - 1] = float(hop[i + 1 : f + 1].sum()) + local
    return lever
