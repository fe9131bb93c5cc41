"""Write the sample CL files shipped with postproc (deterministic: fixed seeds, fixed formats).

    python samples/make_samples.py            # writes samples/*.cls next to this script
    python samples/make_samples.py --bench N  # prints an NX file with about N motions to stdout

The parts are synthetic (written by us from the geometry below, no CAM output is copied); the
record formats follow what NX (CLSF, "advanced" style) and the Fusion/SolidWorks APT posts write:

* ``nx_variable_contour.cls``: NX CLSF, two operations (5-axis variable-contour finish of a curved
  surface with a Ø10 ball mill, then a Ø6 ball mill on a second MCS), a tool change, rapids,
  engage/retract CIRCLE arcs, tool axis tilted 10–40° from the surface normal (lead angle in the
  feed direction) and within 45° of +z, written only when it changes (modal axis). Points within
  x 0..300, y 0..200, z 0..80 mm of each MCS.
* ``fusion_apt.cls``: APT in the Fusion/SolidWorks dialect: CRLF, ``UNIT/MM``, ``CSYS``,
  ``RAPID/``, value-first ``FEDRAT/250,MMPM`` and ``SPINDL/8000,RPM,CLW``, ``MULTAX``, ``COOLNT``,
  ``PPRINT``, ``MOVARC``, ``FINI``; a 3-axis pocket with arcs and a 5-axis swarf pass.
  Points within x 0..250, y 0..150, z -20..60 mm.
* ``nx_3plus2.cls``: NX CLSF 3+2: three operations with fixed tool axes (0°, 20°, 35° from +z),
  a face raster on each tilted plane, and drilled holes (CYCLE/DRILL and CYCLE/DRILL,DEEP, with
  NX's signed FEDTO: the bottom's offset from the GOTO point, negative below it) along the
  tilted axis. Points within x 0..200, y 0..150, z 0..100 mm.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def f4(v: float) -> str:
    s = f"{v:.4f}"
    return "0.0000" if s == "-0.0000" else s


def f7(v: float) -> str:
    s = f"{v:.7f}"
    return "0.0000000" if s == "-0.0000000" else s


class Writer:
    """Accumulates CL lines; remembers the last written axis (the modal axis)."""

    def __init__(self, axis_step_deg: float = 0.5) -> None:
        self.lines: list[str] = []
        self.axis: np.ndarray | None = None
        self.axis_cos = math.cos(math.radians(axis_step_deg))
        self.last: np.ndarray | None = None

    def add(self, line: str) -> None:
        self.lines.append(line)

    def goto(self, p: np.ndarray, a: np.ndarray | None = None, force_axis: bool = False) -> None:
        """NX GOTO: the axis is written only when it changed by more than the axis step."""
        if a is not None and (force_axis or self.axis is None or float(a @ self.axis) < self.axis_cos):
            a = unit(a)
            self.add(f"GOTO/{f4(p[0])},{f4(p[1])},{f4(p[2])},{f7(a[0])},{f7(a[1])},{f7(a[2])}")
            self.axis = a
        else:
            self.add(f"GOTO/{f4(p[0])},{f4(p[1])},{f4(p[2])}")
        self.last = np.array([float(f4(p[0])), float(f4(p[1])), float(f4(p[2]))])


# ---------------------------------------------------------------------------------------- NX 5-axis
def surface(x: np.ndarray, y: np.ndarray, phase: float) -> tuple[np.ndarray, np.ndarray]:
    """A curved, slightly wavy surface z(x, y) mm (height 18..52) and its unit normal (N, 3)."""
    z = 35.0 + 12.0 * np.sin(np.pi * x / 300.0 + phase) * np.cos(np.pi * (y - 100.0) / 220.0) + 4.0 * np.sin(
        2 * np.pi * y / 200.0
    )
    dzdx = 12.0 * np.pi / 300.0 * np.cos(np.pi * x / 300.0 + phase) * np.cos(np.pi * (y - 100.0) / 220.0)
    dzdy = -12.0 * np.pi / 220.0 * np.sin(np.pi * x / 300.0 + phase) * np.sin(
        np.pi * (y - 100.0) / 220.0
    ) + 4.0 * 2 * np.pi / 200.0 * np.cos(2 * np.pi * y / 200.0)
    n = unit(np.stack([-dzdx, -dzdy, np.ones_like(x)], axis=-1))
    return z, n


def tilted_axes(n: np.ndarray, feed_dir: np.ndarray, tilt_deg: np.ndarray) -> np.ndarray:
    """Tool axes tilted ``tilt_deg`` from the normals ``n`` towards the feed direction, turned
    to the upward side so that the axis stays within 45° of +z."""
    d = feed_dir - (feed_dir * n).sum(-1, keepdims=True) * n
    d = unit(d)
    d = np.where(d[:, 2:3] < 0, -d, d)  # lead towards the side that goes up
    t = np.radians(tilt_deg)[:, None]
    return unit(np.cos(t) * n + np.sin(t) * d)


def raster_pass(
    w: Writer,
    y: float,
    x0: float,
    x1: float,
    step: float,
    radius: float,
    phase: float,
    tilt: tuple[float, float],
    rng: np.random.Generator,
    feeds: dict[str, float],
) -> None:
    """One pass along x at height ``y``: rapid in, approach, engage arc, cut, retract arc, rapid out."""
    sign = 1.0 if x1 > x0 else -1.0
    count = int(round(abs(x1 - x0) / step)) + 1
    x = np.linspace(x0, x1, count)
    yy = np.full_like(x, y) + 0.05 * rng.standard_normal(count).cumsum() / math.sqrt(count)
    z, n = surface(x, yy, phase)
    lo, hi = tilt
    tilt_deg = lo + (hi - lo) * 0.5 * (1 + np.sin(2 * np.pi * x / 280.0 + y / 37.0))
    feed_dir = np.tile([sign, 0.0, 0.0], (count, 1))
    a = tilted_axes(n, feed_dir, tilt_deg)
    contact = np.stack([x, yy, z], axis=-1)
    tip = contact + radius * n - radius * a  # ball centre minus R along the axis
    r_arc = 5.0
    first, last = tip[0], tip[-1]
    # the engage arc lies in the vertical plane of the pass: centre above the first point
    engage_centre = first + np.array([0.0, 0.0, r_arc])
    engage_start = engage_centre + np.array([-sign * r_arc, 0.0, 0.0])
    # NX writes a CIRCLE's axis against the motion (clockwise about it): this arc turns
    # counter-clockwise about (0, -sign, 0), so the file gets (0, sign, 0)
    normal = np.array([0.0, sign, 0.0])
    clear = 75.0
    w.add("PAINT/COLOR,186")
    w.add("RAPID")
    w.goto(np.array([engage_start[0], engage_start[1], clear]), a[0])
    w.add("PAINT/COLOR,211")
    w.add(f"FEDRAT/MMPM,{feeds['approach']:.4f}")
    w.goto(engage_start)
    w.add("PAINT/COLOR,42")
    w.add(f"FEDRAT/MMPM,{feeds['engage']:.4f}")
    w.add(
        "CIRCLE/" + ",".join(f4(v) for v in engage_centre) + "," + ",".join(f7(v) for v in normal)
        + f",{f4(r_arc)},0.0100,0.0000,{f4(2 * radius)},{f4(radius)}"
    )
    w.goto(first, a[0], force_axis=True)
    w.add("PAINT/COLOR,31")
    w.add(f"FEDRAT/MMPM,{feeds['cut']:.4f}")
    for k in range(1, count):
        w.goto(tip[k], a[k])
    retract_centre = last + np.array([0.0, 0.0, r_arc])
    retract_end = retract_centre + np.array([sign * r_arc, 0.0, 0.0])
    w.add("PAINT/COLOR,37")
    w.add(
        "CIRCLE/" + ",".join(f4(v) for v in retract_centre) + "," + ",".join(f7(v) for v in normal)
        + f",{f4(r_arc)},0.0100,0.0000,{f4(2 * radius)},{f4(radius)}"
    )
    w.goto(retract_end)
    w.add("PAINT/COLOR,186")
    w.add("RAPID")
    w.goto(np.array([retract_end[0], retract_end[1], clear]))


def msys_line(origin: np.ndarray, x: np.ndarray, y: np.ndarray) -> str:
    return "MSYS/" + ",".join(f4(v) for v in origin) + "," + ",".join(f7(v) for v in (*x, *y))


def nx_header(w: Writer, op: str, tool: str) -> None:
    w.add(f"TOOL PATH/{op},TOOL,{tool}")


def nx_variable_contour(scale_passes: float = 1.0, seed: int = 2026) -> str:
    rng = np.random.default_rng(seed)
    w = Writer()
    w.add("$$ NX CLSF (advanced style), synthetic part written by postproc samples/make_samples.py")
    w.add("$$-> MFGNO")
    w.add("$$-> CLSF_STYLE/ADVANCED")
    # operation 1: Ø10 ball mill, raster along x, lead angle 10..40° from the normal
    nx_header(w, "VC_FINISH_BALL10", "BALL_MILL_D10")
    w.add("TLDATA/MILL,10.0000,5.0000,75.0000,0.0000,0.0000")
    w.add(msys_line(np.zeros(3), np.array([1.0, 0, 0]), np.array([0, 1.0, 0])))
    w.add("$$ centerline data")
    w.add("PAINT/PATH")
    w.add("PAINT/SPEED,10")
    w.add("LOAD/TOOL,1,ADJUST,1")
    w.add("SELECT/TOOL,2")
    w.add("SPINDL/RPM,12000.0000,CLW")
    w.add("COOLNT/AIR")
    feeds = {"approach": 3000.0, "engage": 800.0, "cut": 2500.0}
    n_pass = max(2, int(round(40 * scale_passes)))
    ys = np.linspace(15.0, 185.0, n_pass)
    for k, y in enumerate(ys):
        x0, x1 = (12.0, 288.0) if k % 2 == 0 else (288.0, 12.0)
        raster_pass(w, float(y), x0, x1, 1.6, 5.0, 0.0, (10.0, 40.0), rng, feeds)
    w.add("PAINT/SPEED,10")
    w.add("PAINT/TOOL,NOMORE")
    w.add("END-OF-PATH")
    # operation 2: Ø6 ball mill on an MCS shifted 20 mm and turned 5° about z
    nx_header(w, "VC_FINISH_BALL6", "BALL_MILL_D6")
    w.add("TLDATA/MILL,6.0000,3.0000,50.0000,0.0000,0.0000")
    c, s = math.cos(math.radians(5.0)), math.sin(math.radians(5.0))
    w.add(msys_line(np.array([20.0, 10.0, 0.0]), np.array([c, s, 0.0]), np.array([-s, c, 0.0])))
    w.add("$$ centerline data")
    w.add("PAINT/PATH")
    w.add("LOAD/TOOL,2,ADJUST,2")
    w.add("SPINDL/RPM,16000.0000,CLW")
    feeds = {"approach": 3000.0, "engage": 600.0, "cut": 1800.0}
    n_pass = max(2, int(round(14 * scale_passes)))
    ys = np.linspace(40.0, 160.0, n_pass)
    for k, y in enumerate(ys):
        x0, x1 = (40.0, 220.0) if k % 2 == 0 else (220.0, 40.0)
        raster_pass(w, float(y), x0, x1, 1.2, 3.0, 0.4, (12.0, 30.0), rng, feeds)
    w.add("SPINDL/OFF")
    w.add("PAINT/TOOL,NOMORE")
    w.add("END-OF-PATH")
    return "\n".join(w.lines) + "\n"


# ---------------------------------------------------------------------------------------- APT
def fusion_apt(seed: int = 7) -> str:
    rng = np.random.default_rng(seed)
    out: list[str] = []

    def goto(p: np.ndarray, a: np.ndarray | None = None) -> None:
        s = ", ".join(f"{v:.3f}" for v in p)
        if a is not None:
            s += ", " + ", ".join(f"{v:.6f}" for v in unit(a))
        out.append(f"GOTO / {s}")

    out.append("$$ Fusion/SolidWorks CAM APT dialect, synthetic part (postproc samples/make_samples.py)")
    out.append("PARTNO BRACKET_POCKET")
    out.append("UNIT/MM")
    out.append("MULTAX/ON")
    out.append("MACHIN/MILL, 1")
    # CSYS: a 3x4 matrix row by row (rotation | origin), 3° about z, origin (15, 5, 0)
    c, s = math.cos(math.radians(3.0)), math.sin(math.radians(3.0))
    out.append(
        f"CSYS/ {c:.7f}, {-s:.7f}, 0.0000000, 15.0000, {s:.7f}, {c:.7f}, 0.0000000, 5.0000, "
        "0.0000000, 0.0000000, 1.0000000, 0.0000"
    )
    out.append("PPRINT OPERATION 1: POCKET1 (adaptive, 3-axis)")
    out.append("LOADTL/1")
    out.append("CUTTER/12.000000, 0.000000, 0.000000, 0.000000, 0.000000, 0.000000, 40.000000")
    out.append("SPINDL/8000, RPM, CLW")
    out.append("COOLNT/FLOOD")
    out.append("RAPID/")
    goto(np.array([30.0, 30.0, 50.0]), np.array([0.0, 0.0, 1.0]))
    out.append("RAPID/")
    goto(np.array([30.0, 30.0, 5.0]))
    out.append("FEDRAT/ 500.000, MMPM")
    # rectangular pocket 30..220 x 30..120 with rounded corners (MOVARC), three depths
    r = 10.0
    # the pocket wall, counter-clockwise about +z: (arc centre, arc end, then a straight edge to)
    wall = [
        ((30.0 + r, 30.0 + r), (30.0 + r, 30.0), (220.0 - r, 30.0)),
        ((220.0 - r, 30.0 + r), (220.0, 30.0 + r), (220.0, 120.0 - r)),
        ((220.0 - r, 120.0 - r), (220.0 - r, 120.0), (30.0 + r, 120.0)),
        ((30.0 + r, 120.0 - r), (30.0, 120.0 - r), (30.0, 30.0 + r)),
    ]
    for depth in (-5.0, -10.0, -15.0):
        goto(np.array([30.0, 30.0 + r, depth]))
        out.append("FEDRAT/ 1200.000, MMPM")
        for (cx, cy), (ex, ey), (lx, ly) in wall:
            out.append(
                f"MOVARC/ {cx:.3f}, {cy:.3f}, {depth:.3f}, 0.000000, 0.000000, 1.000000, {r:.3f}, "
                "ANGLE, 90.000"
            )
            goto(np.array([ex, ey, depth]))
            goto(np.array([lx, ly, depth]))
        # clear the middle with a zig-zag
        ys = np.arange(30.0 + 2 * r, 120.0 - 2 * r + 1e-9, 8.0)
        for k, y in enumerate(ys):
            xa, xb = (40.0, 210.0) if k % 2 == 0 else (210.0, 40.0)
            jitter = 0.002 * rng.standard_normal()
            for x in np.linspace(xa, xb, 18):
                goto(np.array([x, y + jitter, depth]))
        out.append("RAPID/")
        goto(np.array([40.0, 30.0 + r, 5.0]))
        out.append("RAPID/")
        goto(np.array([30.0, 30.0 + r, 5.0]))
        out.append("FEDRAT/ 500.000, MMPM")
    out.append("RAPID/")
    goto(np.array([30.0, 30.0 + r, 50.0]))
    out.append("COOLNT/OFF")
    # operation 2: 5-axis swarf along a sloped wall with the axis tilted up to 30°
    out.append("PPRINT OPERATION 2: SWARF1 (5-axis)")
    out.append("LOADTL/2")
    out.append("CUTTER/8.000000, 0.000000, 0.000000, 0.000000, 0.000000, 0.000000, 30.000000")
    out.append("SPINDL/10000, RPM, CLW")
    out.append("COOLNT/MIST")
    out.append("RAPID/")
    goto(np.array([20.0, 135.0, 55.0]), np.array([0.0, 0.3, 1.0]))
    out.append("FEDRAT/ 800.000, MMPM")
    xs = np.linspace(20.0, 230.0, 220)
    for level, zc in enumerate((-2.0, -8.0)):
        seq = xs if level % 2 == 0 else xs[::-1]
        for x in seq:
            tilt = math.radians(15.0 + 15.0 * math.sin(math.pi * (x - 20.0) / 210.0))
            a = np.array([0.15 * math.sin(x / 40.0), math.sin(tilt), math.cos(tilt)])
            y = 135.0 + 6.0 * math.sin(x / 35.0)
            goto(np.array([x, y, zc + 3.0 * math.cos(x / 50.0)]), a)
        out.append("FEDRAT/ 1500.000, MMPM")
    out.append("RAPID/")
    goto(np.array([230.0, 140.0, 55.0]))
    out.append("COOLNT/OFF")
    out.append("SPINDL/OFF")
    out.append("END")
    out.append("FINI")
    return "\r\n".join(out) + "\r\n"


# ---------------------------------------------------------------------------------------- 3+2
def rot_x(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def nx_3plus2(seed: int = 11) -> str:
    rng = np.random.default_rng(seed)
    w = Writer()
    w.add("$$ NX CLSF 3+2 positioning, synthetic part written by postproc samples/make_samples.py")
    w.add("$$-> MFGNO")
    faces = [
        # name, tool, rotation of the face frame, centre of the face (mm), half sizes (mm)
        ("FACE_TOP", "FLAT_D16", np.eye(3), np.array([100.0, 75.0, 60.0]), (70.0, 50.0)),
        ("FACE_TILT20", "FLAT_D16", rot_x(-20.0), np.array([90.0, 60.0, 55.0]), (55.0, 35.0)),
        ("FACE_TILT35", "FLAT_D16", rot_y(35.0), np.array([110.0, 80.0, 50.0]), (40.0, 40.0)),
    ]
    tool_loaded = False
    for name, tool, R, centre, (hu, hv) in faces:
        w.add(f"TOOL PATH/{name},TOOL,{tool}")
        w.add("TLDATA/MILL,16.0000,0.0000,60.0000,0.0000,0.0000")
        w.add(msys_line(np.zeros(3), np.array([1.0, 0, 0]), np.array([0, 1.0, 0])))
        w.add("$$ centerline data")
        if not tool_loaded:
            w.add("LOAD/TOOL,3,ADJUST,3")
            w.add("SPINDL/RPM,6000.0000,CLW")
            tool_loaded = True
        a = R[:, 2]
        u, v = R[:, 0], R[:, 1]
        clear = centre + 30.0 * a
        w.add("RAPID")
        w.goto(clear + (-hu) * u + (-hv) * v, a, force_axis=True)
        w.add("FEDRAT/MMPM,1000.0000")
        step = 11.0
        vs = np.arange(-hv, hv + 1e-9, step)
        for k, vv in enumerate(vs):
            us = np.linspace(-hu, hu, 12) if k % 2 == 0 else np.linspace(hu, -hu, 12)
            jitter = 0.01 * rng.standard_normal()
            for uu in us:
                w.goto(centre + uu * u + (vv + jitter) * v)
            if k == 0:
                w.add("FEDRAT/MMPM,1600.0000")
        w.add("RAPID")
        w.goto(centre + 30.0 * a)
        w.add("END-OF-PATH")
    # holes on the 20° face: CYCLE/DRILL, and deep holes on the 35° face: CYCLE/DRILL,DEEP
    w.add("TOOL PATH/DRILL_TILT20,TOOL,DRILL_D8")
    w.add("TLDATA/DRILL,8.0000,118.0000,80.0000,0.0000")
    w.add(msys_line(np.zeros(3), np.array([1.0, 0, 0]), np.array([0, 1.0, 0])))
    w.add("LOAD/TOOL,4,ADJUST,4")
    w.add("SPINDL/RPM,3000.0000,CLW")
    R, centre = rot_x(-20.0), np.array([90.0, 60.0, 55.0])
    a = R[:, 2]
    w.add("RAPID")
    w.goto(centre + 40.0 * a, a, force_axis=True)
    w.add("CYCLE/DRILL,RAPTO,3.0000,FEDTO,-12.0000,MMPM,250.0000")
    for uu, vv in ((-30.0, -15.0), (0.0, -15.0), (30.0, -15.0), (-30.0, 15.0), (30.0, 15.0)):
        w.goto(centre + uu * R[:, 0] + vv * R[:, 1])
    w.add("CYCLE/OFF")
    R, centre = rot_y(35.0), np.array([110.0, 80.0, 50.0])
    a = R[:, 2]
    w.add("RAPID")
    w.goto(centre + 40.0 * a, a, force_axis=True)
    w.add("CYCLE/DRILL,DEEP,RAPTO,3.0000,FEDTO,-20.0000,STEP,6.0000,MMPM,180.0000")
    for uu, vv in ((-20.0, -20.0), (20.0, -20.0), (0.0, 20.0)):
        w.goto(centre + uu * R[:, 0] + vv * R[:, 1])
    w.add("CYCLE/OFF")
    w.add("RAPID")
    w.goto(centre + 40.0 * a)
    w.add("END-OF-PATH")
    return "\n".join(w.lines) + "\n"


SAMPLES = {
    "nx_variable_contour.cls": lambda: nx_variable_contour(),
    "fusion_apt.cls": fusion_apt,
    "nx_3plus2.cls": nx_3plus2,
}


def bench_text(motions: int) -> str:
    """An NX file like ``nx_variable_contour.cls`` scaled to about ``motions`` GOTOs."""
    base = nx_variable_contour(scale_passes=1.0)
    per = base.count("\nGOTO/")
    return nx_variable_contour(scale_passes=motions / per)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bench", type=int, help="print an NX file with about this many motions")
    ap.add_argument("--out", type=Path, default=HERE, help="directory for the samples")
    args = ap.parse_args()
    if args.bench:
        sys.stdout.write(bench_text(args.bench))
        return
    for name, make in SAMPLES.items():
        text = make()
        (args.out / name).write_bytes(text.encode("ascii"))
        print(f"wrote {args.out / name} ({len(text.encode()):,} bytes, {text.count('GOTO')} GOTOs)")


if __name__ == "__main__":
    main()
