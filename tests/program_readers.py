"""Readers of emitted KRL and RAPID programs, written for the tests and independent of the emitters.

They read a program the way the controller runs it: KRL follows the calls into the part files and
reads SPLINE blocks as the spline planner does; RAPID is loaded into a simulated task (modules linked
with their data, late-bound calls, Load/StartLoad/WaitLoad/UnLoad). No tests here: the re-read
tests (``test_emit_reread``) compare what these readers return with the plan.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

NUM = r"-?\d+(?:\.\d+)?"
NOTE = re.compile(r"[;!] n=(\d+) line=(\d+) g=(-?\d+\.\d) k=(\S+)$")
#: The comment of a move the plan adds between the CL motions: its kind, the transition's reason.
ADDED = re.compile(
    r"[;!] (home|start|retract|reorient|approach|tool_change|travel) \((\w+)\) .*\[(PTP|LIN)\]$"
)


@dataclass
class Motion:
    n: int
    line: int
    kind: str  # "ptp" | "lin" (KRL) / "absj" | "movel" (RAPID)
    frame: str  # $BASE variable / wobj name in force
    values: list[float] = field(default_factory=list)  # xyz+abc, xyz+quat, or axis values
    conf: list[int] = field(default_factory=list)
    point: str = ""  # KRL: E6AXIS name
    speed: float | None = None  # m/s in force
    approx: bool = False  # blended into the next motion (not an exact stop)
    tool: str = ""
    segment: str = ""  # KRL spline: "SPL" | "SLIN"
    block: int = -1  # KRL spline: number of its SPLINE block in the program
    dwell: float = 0.0  # s the program waits at its end (KRL WAIT SEC, RAPID WaitTime \InPos)


def parse_frame(text: str) -> list[float]:
    m = re.fullmatch(rf"\{{X ({NUM}),Y ({NUM}),Z ({NUM}),A ({NUM}),B ({NUM}),C ({NUM})\}}", text)
    assert m, text
    return [float(v) for v in m.groups()]


def read_krl(files: dict[str, bytes], main: str) -> tuple[list[Motion], dict[str, str]]:
    """Motions of a KRL program (following calls into parts) and all .dat declarations.

    Every file must also run on its own: it starts with the INI fold (BAS #INITMOV) and sets $TOOL,
    $ADVANCE (3 to 5), $APO.CDIS and the PTP speed before its first motion. Path moves are
    ``LIN … [C_DIS]`` or segments in ``SPLINE … ENDSPLINE [C_SPL]`` blocks (nothing but segments
    and comments inside): a segment is blended unless it is the last of a block that ends
    without ``C_SPL``. ``WAIT SEC`` after a motion is its dwell (it must end in an exact stop)."""
    decls: dict[str, str] = {}
    for name, data in files.items():
        if name.endswith(".dat"):
            for line in data.decode("cp1252").split("\r\n"):
                m = re.match(r"DECL (?:FRAME|E6AXIS|E6POS|LOAD) (\w+)=(\{.*\})$", line)
                if m:
                    decls[f"{name[:-4]}.{m.group(1)}"] = m.group(2)
    motions: list[Motion] = []
    state: dict[str, object] = {"base": "", "tool": "", "speed": None}
    loads: list[str] = []
    blocks = [0]

    def run(module: str) -> None:
        text = files[f"{module}.src"].decode("cp1252")
        assert "\n" not in text.replace("\r\n", ""), "bare LF in a CRLF program"
        lines = text.split("\r\n")
        assert lines[-1] == "" and lines[-2] == "END"
        assert any(re.fullmatch(rf"DEF {module}\( \)", ln) for ln in lines)
        code = [ln.strip() for ln in lines if ln.strip() and not ln.strip().startswith(("&", ";"))]
        first_motion = next((i for i, c in enumerate(code) if c.startswith(("PTP ", "LIN ", "SPLINE"))),
                            len(code))
        head = code[:first_motion]
        assert "BAS (#INITMOV,0 )" in head, f"{module}: no INI fold before the first motion"
        advance = [c for c in head if c.startswith("$ADVANCE")]
        assert advance and 3 <= int(advance[-1].split("=")[1]) <= 5, f"{module}: $ADVANCE {advance}"
        for needed in ("$TOOL = ", "$APO.CDIS = ", "BAS (#VEL_PTP,"):
            assert any(c.startswith(needed) for c in head), f"{module}: {needed} not set before motions"
        in_block: list[Motion] | None = None
        for line in code:
            if in_block is not None:
                if m := re.fullmatch(r"(SPL|SLIN) (\{[^}]*\}) ; (.*)", line):
                    note = NOTE.search(line)
                    assert note, line
                    mo = Motion(int(note.group(1)), int(note.group(2)), "lin", str(state["base"]),
                                parse_frame(m.group(2)), speed=state["speed"],  # type: ignore[arg-type]
                                approx=True, tool=str(state["tool"]), segment=m.group(1), block=blocks[0])
                    in_block.append(mo)
                    motions.append(mo)
                elif m := re.fullmatch(r"ENDSPLINE( C_SPL)?", line):
                    assert in_block, "an empty SPLINE block"
                    in_block[-1].approx = bool(m.group(1))
                    in_block = None
                    blocks[0] += 1
                else:
                    raise AssertionError(f"{module}: {line!r} inside a SPLINE block")
            elif line == "SPLINE":
                in_block = []
            elif m := re.fullmatch(r"\$BASE = (\w+)", line):
                state["base"] = f"{module}.{m.group(1)}"
            elif m := re.fullmatch(r"\$TOOL = (\w+)", line):
                state["tool"] = f"{module}.{m.group(1)}"
            elif m := re.fullmatch(r"\$LOAD = (\w+)", line):
                loads.append(f"{module}.{m.group(1)}")
            elif m := re.fullmatch(rf"\$VEL\.CP = ({NUM})", line):
                state["speed"] = float(m.group(1))
            elif m := re.fullmatch(
                rf"PTP \{{A1 ({NUM}),A2 ({NUM}),A3 ({NUM}),A4 ({NUM}),A5 ({NUM}),A6 ({NUM})\}} ; .*", line
            ):
                added = ADDED.search(line)
                assert added and added.group(3) == "PTP", line
                motions.append(Motion(0, 0, f"added-{added.group(1)}", str(state["base"]),
                                      [float(v) for v in m.groups()], point="PTP", tool=str(state["tool"])))
            elif (m := re.fullmatch(r"LIN (\{[^}]*\}) ; (.*)", line)) and ADDED.search(line):
                added = ADDED.search(line)
                assert added and added.group(3) == "LIN", line
                motions.append(Motion(0, 0, f"added-{added.group(1)}", str(state["base"]),
                                      parse_frame(m.group(1)), speed=state["speed"],  # type: ignore[arg-type]
                                      tool=str(state["tool"])))
            elif m := re.fullmatch(r"PTP (\w+) ; (.*)", line):
                note = NOTE.search(line)
                assert note, line
                motions.append(Motion(int(note.group(1)), int(note.group(2)), "ptp", str(state["base"]),
                                      point=f"{module}.{m.group(1)}", tool=str(state["tool"])))
            elif m := re.fullmatch(r"LIN (\{[^}]*\})( C_DIS)? ; (.*)", line):
                note = NOTE.search(line)
                assert note, line
                motions.append(Motion(int(note.group(1)), int(note.group(2)), "lin", str(state["base"]),
                                      parse_frame(m.group(1)), speed=state["speed"],  # type: ignore[arg-type]
                                      approx=bool(m.group(2)), tool=str(state["tool"])))
            elif m := re.fullmatch(rf"WAIT SEC ({NUM}) ; .*", line):
                # an advance-run stop: the motion before it cannot be blended, it must stop there
                assert motions and not motions[-1].approx, f"{module}: WAIT SEC after a blended motion"
                motions[-1].dwell += float(m.group(1))
            elif m := re.fullmatch(r"(\w+)\( \)", line):
                run(m.group(1))
            else:
                assert re.fullmatch(
                    r"DEF \w+\( \)|END|\$ORI_TYPE = #VAR|\$APO\.CDIS = [\d.]+|BAS \(#VEL_PTP,\d+\.\d \)|"
                    r"\$ADVANCE = [3-5]|"
                    r"GLOBAL INTERRUPT DECL 3 WHEN \$STOPMESS==TRUE DO IR_STOPM \( \)|INTERRUPT ON 3|"
                    r"BAS \(#INITMOV,0 \)", line), f"unexpected executable KRL line: {line!r}"
        assert in_block is None, f"{module}: SPLINE without ENDSPLINE"

    run(main)
    decls["$LOAD"] = ",".join(loads)
    return motions, decls


@dataclass
class RapidModule:
    """One parsed RAPID module: its global and LOCAL data declarations and its procedures."""

    name: str
    data: dict[str, str]  # global data name -> value text
    local: dict[str, str]  # LOCAL data name -> value text ("" for a VAR without a value)
    procs: dict[str, list[str]]  # procedure -> its statements (comments and blank lines left out)


def parse_rapid_module(text: str) -> RapidModule:
    assert "\n" not in text.replace("\r\n", ""), "bare LF in a CRLF program"
    lines = [ln.strip() for ln in text.split("\r\n")]
    assert lines[-1] == "" and lines[-2] == "ENDMODULE" and lines[0].startswith("MODULE ")
    mod = RapidModule(lines[0].split()[1], {}, {}, {})
    current: str | None = None
    for line in lines[1:-2]:
        if not line or line.startswith("!"):
            continue
        if m := re.fullmatch(r"(LOCAL )?(?:TASK )?(?:PERS|CONST|VAR) (\w+) (\w+)(?::=(.*))?;", line):
            assert current is None, f"data declaration inside a routine: {line!r}"
            (mod.local if m.group(1) else mod.data)[m.group(3)] = m.group(4) or ""
        elif m := re.fullmatch(r"PROC (\w+)\(\)", line):
            assert current is None and m.group(1) not in mod.procs, line
            current = m.group(1)
            mod.procs[current] = []
        elif line == "ENDPROC":
            assert current is not None, line
            current = None
        else:
            assert current is not None, f"statement outside a routine: {line!r}"
            mod.procs[current].append(line)
    assert current is None, "PROC without ENDPROC"
    return mod


@dataclass
class RapidRun:
    """What the controller did with a program: the motions, and in order every load, late-bound
    call and unload (``("load", module)``, ``("call", procedure, module)``, ``("unload", module)``)."""

    motions: list[Motion]
    decls: dict[str, str]
    log: list[tuple[str, ...]]
    most_parts_loaded: int  # part modules in program memory at once (linked or being loaded)


def run_rapid(files: dict[str, bytes], main: str) -> RapidRun:
    """Load ``main.mod`` into an empty task and run ``main`` as the controller would: ``Load`` /
    ``StartLoad`` + ``WaitLoad`` read a module file from the controller's ``HOME:`` (the output
    folder), link it (no name twice in the task; every data name a statement uses must be declared
    in a loaded module), ``%"proc"%`` calls a procedure of a loaded module, ``UnLoad`` removes it."""
    modules = {name: parse_rapid_module(data.decode("latin-1")) for name, data in files.items()}
    task: dict[str, RapidModule] = {}  # loaded modules by name
    paths: dict[str, str] = {}  # loaded module name -> its file
    pending: dict[str, str] = {}  # load session -> file being loaded
    log: list[tuple[str, ...]] = []
    most = 0
    motions: list[Motion] = []
    decls: dict[str, str] = {}
    f = rf"({NUM})"
    ext = r"\[9E\+09,9E\+09,9E\+09,9E\+09,9E\+09,9E\+09\]"

    def link(file: str) -> None:
        nonlocal most
        assert file in modules, f"{file} is loaded but was not written"
        mod = modules[file]
        assert mod.name not in task, f"module {mod.name} loaded twice"
        names = set(mod.data) | set(mod.procs)
        for other in task.values():
            clash = names & (set(other.data) | set(other.procs))
            assert not clash, f"{mod.name} and {other.name} both declare {sorted(clash)}"
        task[mod.name] = mod
        paths[mod.name] = file
        decls.update(mod.data)
        most = max(most, len(task) - 1)
        log.append(("load", mod.name))

    def value(mod: RapidModule, name: str) -> str:
        if name in mod.local:
            return mod.local[name]
        found = [m.data[name] for m in task.values() if name in m.data]
        assert len(found) == 1, f"{mod.name}: {name} is declared in {len(found)} loaded modules"
        return found[0]

    def file_of(mod: RapidModule, folder: str, name: str) -> str:
        path = value(mod, folder).strip('"') + name
        assert path.startswith("HOME:/"), path
        return path[len("HOME:/"):]

    def run(mod: RapidModule, proc: str) -> None:
        nonlocal most
        for line in mod.procs[proc]:
            note = NOTE.search(line)
            added = ADDED.search(line)
            absj = (rf"MoveAbsJ \[\[{f},{f},{f},{f},{f},{f}\],{ext}\]\\NoEOffs,(\w+),fine,"
                    r"(\w+)\\WObj:=(\w+); ! ")
            if added and (m := re.match(absj, line)):
                assert added.group(3) == "PTP", line
                motions.append(Motion(0, 0, f"added-{added.group(1)}", f"absj:{m.group(9)}",
                                      [float(v) for v in m.groups()[:6]], tool=m.group(8)))
                continue
            movel = (rf"MoveL \[\[{f},{f},{f}\],\[{f},{f},{f},{f}\],\[(-?\d+),(-?\d+),(-?\d+),(-?\d+)\],"
                     rf"{ext}\],(\w+),fine,(\w+)\\WObj:=(\w+); ! ")
            if added and (m := re.match(movel, line)):
                assert added.group(3) == "LIN", line
                g = m.groups()
                sp = re.fullmatch(rf"\[{f},{f},5000,1000\]", value(mod, g[11]))
                assert sp
                motions.append(Motion(0, 0, f"added-{added.group(1)}", g[13], [float(v) for v in g[:7]],
                                      [int(v) for v in g[7:11]], speed=float(sp.group(1)) / 1000.0,
                                      tool=g[12]))
                continue
            if m := re.match(rf"MoveAbsJ \[\[{f},{f},{f},{f},{f},{f}\],{ext}\]\\NoEOffs,(\w+),fine,"
                             r"(\w+)\\WObj:=(\w+); ! ", line):
                assert note, line
                for name in m.groups()[6:]:
                    value(mod, name)  # linked
                motions.append(Motion(int(note.group(1)), int(note.group(2)), "absj", m.group(9),
                                      [float(v) for v in m.groups()[:6]], tool=m.group(8)))
            elif m := re.match(rf"MoveL \[\[{f},{f},{f}\],\[{f},{f},{f},{f}\],\[(-?\d+),(-?\d+),(-?\d+),"
                               rf"(-?\d+)\],{ext}\],(\w+),(\w+),(\w+)\\WObj:=(\w+); ! ", line):
                assert note, line
                g = m.groups()
                for name in (g[11], g[13], g[14]) + (() if g[12] == "fine" else (g[12],)):
                    value(mod, name)  # linked
                sp = re.fullmatch(rf"\[{f},{f},5000,1000\]", value(mod, g[11]))
                assert sp
                motions.append(Motion(int(note.group(1)), int(note.group(2)), "movel", g[14],
                                      [float(v) for v in g[:7]], [int(v) for v in g[7:11]],
                                      speed=float(sp.group(1)) / 1000.0, approx=g[12] != "fine",
                                      tool=g[13]))
            elif m := re.fullmatch(r'Load \\Dynamic, (\w+) \\File:="([\w.]+)";', line):
                link(file_of(mod, m.group(1), m.group(2)))
            elif m := re.fullmatch(r'StartLoad \\Dynamic, (\w+) \\File:="([\w.]+)", (\w+);', line):
                value(mod, m.group(3))
                assert m.group(3) not in pending, f"load session {m.group(3)} in use"
                pending[m.group(3)] = file_of(mod, m.group(1), m.group(2))
                most = max(most, len(task) - 1 + len(pending))  # being read into program memory
            elif m := re.fullmatch(rf"WaitTime \\InPos, ({NUM}); ! .*", line):
                # \InPos: the wait starts when the robot stands still at the motion's end
                assert motions and not motions[-1].approx, f"{mod.name}: WaitTime after a blended motion"
                motions[-1].dwell += float(m.group(1))
            elif m := re.fullmatch(r"WaitLoad (\w+);", line):
                link(pending.pop(m.group(1)))
            elif m := re.fullmatch(r'UnLoad (\w+) \\File:="([\w.]+)";', line):
                file = file_of(mod, m.group(1), m.group(2))
                (name,) = [n for n, p in paths.items() if p == file]
                assert name != mod.name, "a module unloads itself"
                del task[name], paths[name]
                log.append(("unload", name))
            elif m := re.fullmatch(r'%"(\w+)"%;', line):
                owners = [x for x in task.values() if m.group(1) in x.procs]
                assert len(owners) == 1, f"{m.group(1)} is defined in {len(owners)} loaded modules"
                log.append(("call", m.group(1), owners[0].name))
                run(owners[0], m.group(1))
            else:
                assert line in ("ConfJ\\On;", "ConfL\\On;", "ConfL\\Off;"), f"unexpected RAPID line: {line!r}"

    link(f"{main}.mod")
    main_module = task[modules[f"{main}.mod"].name]
    assert main_module.name == main
    run(main_module, "main")
    assert list(task) == [main], f"modules still loaded at the end: {list(task)[1:]}"
    assert not pending, "a load session was never waited for"
    return RapidRun(motions, decls, log, most)


def read_rapid(files: dict[str, bytes], main: str) -> tuple[list[Motion], dict[str, str]]:
    """Motions of a RAPID program as the controller runs it, and every data declaration seen."""
    run = run_rapid(files, main)
    return run.motions, run.decls


def parse_pose(text: str) -> tuple[list[float], list[float]]:
    f = rf"({NUM})"
    m = re.match(rf"\[\[{f},{f},{f}\],\[{f},{f},{f},{f}\]\]", text)
    assert m, text
    v = [float(x) for x in m.groups()]
    return v[:3], v[3:]
