"""Output targets: the plugin registry (entry-point group ``postproc.targets``) and :func:`emit`.

A target is a class (or an instance) registered under the entry-point group, exactly as a third
party would register a Fanuc or Stäubli target in its own ``pyproject.toml``::

    [project.entry-points."postproc.targets"]
    fanuc = "my_package.fanuc:FanucTarget"

It subclasses :class:`Target` (or, for a robot program, ``postproc.emit.skeleton.ProgramTarget``,
which writes it from a few vendor hooks), declares ``name``, ``vendor`` (``"kuka"``, ``"abb"`` or
``None`` for any robot), the file ``suffixes`` it writes (main file first), ``newline``,
``encoding``, ``max_lines`` and the ``options`` it takes (:class:`Option`, checked by
:func:`check_options`), and implements :meth:`Target.render`, which returns the files as text with
``"\\n"`` line ends. :func:`emit` checks the vendor and the options, converts newlines, encodes, and
returns bytes, so the same plan and options always give the same bytes.
"""

from __future__ import annotations

import datetime as _dt
import os
import textwrap
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any, ClassVar

from postproc.emit import environment
from postproc.errors import TargetError
from postproc.optimise.plan import Plan
from postproc.resources import templates_dir

GROUP = "postproc.targets"
NEWLINES = {"lf": "\n", "crlf": "\r\n"}


@dataclass
class RenderContext:
    """What a target's ``render`` gets besides the plan: options, templates, a place for warnings."""

    program: str  # requested program name (from the CL file's part name or -o); targets sanitise it
    max_lines: int | None  # split limit for this run (None: never split)
    template_path: tuple[str, ...]  # Jinja search path: user overrides first, then the built-ins
    stamp: str | None  # ISO time stamp to write into headers, or None (byte-identical output)
    source: str  # the CL file's name (no directory), for headers
    options: dict[str, Any] = field(default_factory=dict)  # the target's options, checked (Target.options)
    warnings: list[str] = field(default_factory=list)

    def render(self, template: str, context: Mapping[str, Any]) -> str:
        """Render one template of this target with ``context`` (plus ``stamp`` and ``source``)."""
        full = {"stamp": self.stamp, "source": self.source, **context}
        return environment.render(self.template_path, template, full)

    def warn(self, message: str) -> None:
        self.warnings.append(message)


@dataclass(frozen=True)
class Option:
    """An option a target takes: ``emit(plan, target, name=value)`` or on the command line
    ``--target-option name=value`` (``flag``: a flag of its own, such as ``--krl-motion``).

    ``choices`` the texts it may be; without choices an integer in ``[low, high]``. A text from the
    command line is converted; a value of another type or outside its range is refused.
    """

    name: str
    help: str
    choices: tuple[str, ...] = ()
    low: int | None = None
    high: int | None = None
    flag: str = ""

    def value(self, raw: object, target: str) -> str | int:
        what = f"option {self.name} of target {target}"
        if self.choices:
            if raw not in self.choices:
                raise TargetError(f"{what} must be one of {', '.join(self.choices)}, got {raw!r}")
            return str(raw)
        try:
            number = int(raw) if isinstance(raw, int | str) and not isinstance(raw, bool) else None
        except ValueError:
            number = None
        if number is None:
            raise TargetError(f"{what} must be an integer, got {raw!r}")
        if (self.low is not None and number < self.low) or (self.high is not None and number > self.high):
            raise TargetError(f"{what} must be in [{self.low}, {self.high}], got {number}")
        return number


class Target:
    """Base class of every output target (built-in or third party)."""

    name: ClassVar[str] = ""
    vendor: ClassVar[str | None] = None  # "kuka" | "abb" | None (any robot)
    description: ClassVar[str] = ""
    suffixes: ClassVar[tuple[str, ...]] = ()  # file suffixes written, the main file's first
    newline: ClassVar[str] = "\n"
    encoding: ClassVar[str] = "ascii"
    max_lines: ClassVar[int | None] = None  # default split size in lines per file
    options: ClassVar[tuple[Option, ...]] = ()  # the options it takes beyond emit()'s own

    def template_dirs(self) -> tuple[Path, ...]:
        """Built-in template directories of this target (a third party returns its own)."""
        return (templates_dir() / self.name,)

    def render(self, plan: Plan, ctx: RenderContext) -> dict[str, str]:  # pragma: no cover
        """File name -> text with ``"\\n"`` newlines."""
        raise NotImplementedError


@dataclass(frozen=True)
class Rendered:
    """The result of :func:`render`: file name -> bytes, plus the warnings of the emit stage."""

    files: dict[str, bytes]
    warnings: tuple[str, ...]
    target: Target


def available() -> dict[str, metadata.EntryPoint]:
    """Registered targets by name, sorted (a later duplicate of a name is ignored)."""
    found: dict[str, metadata.EntryPoint] = {}
    for ep in metadata.entry_points(group=GROUP):
        found.setdefault(ep.name, ep)
    return dict(sorted(found.items()))


def get_target(target: str | Target) -> Target:
    """A target instance by name (loaded from its entry point), or ``target`` itself."""
    if isinstance(target, Target):
        return target
    eps = available()
    if target not in eps:
        names = ", ".join(eps) or "none"
        raise TargetError(f"unknown target {target!r} (available: {names})")
    try:
        obj = eps[target].load()
    except Exception as err:  # a broken plugin must not crash with a traceback
        raise TargetError(f"target {target!r} ({eps[target].value}) cannot be loaded: {err}") from err
    try:
        inst = obj() if isinstance(obj, type) else obj
    except Exception as err:
        raise TargetError(f"target {target!r} ({eps[target].value}) cannot be created: {err}") from err
    if not isinstance(inst, Target):
        raise TargetError(f"target {target!r} ({eps[target].value}) is not a postproc Target")
    if not inst.name:
        raise TargetError(f"target {target!r} ({eps[target].value}) declares no name")
    return inst


def describe(names: list[str]) -> str:
    """One help line per target: name, vendor, description, then its options, one line each (a
    broken plugin says so)."""
    lines = []
    for name in names:
        try:
            t = get_target(name)
            vendor = t.vendor.upper() if t.vendor else "any robot"
            lines.append(f"  {name:<8} {t.description} [{vendor}]")
            for o in t.options:
                values = "|".join(o.choices) if o.choices else f"{o.low}..{o.high}"
                lines.append(textwrap.fill(f"{o.name}={values}: {o.help}", width=96,
                                           initial_indent=" " * 13, subsequent_indent=" " * 15))
        except TargetError as err:
            lines.append(f"  {name:<8} (cannot be loaded: {err})")
    return "\n".join(lines) or "  none"


def check_vendor(target: Target, plan_vendor: str, robot_name: str) -> None:
    """Refuse a target for another vendor than the robot's (a ``generic`` robot takes any target)."""
    if target.vendor is not None and plan_vendor not in (target.vendor, "generic"):
        raise TargetError(
            f"target {target.name} writes {target.vendor.upper()} programs, but the cell's robot "
            f"{robot_name} is {plan_vendor.upper()}; choose a matching --target or --cell"
        )


def check_options(target: Target, options: Mapping[str, object]) -> dict[str, object]:
    """``options`` checked against the options ``target`` declares (None: not given, dropped).

    An option of another target, an unknown one or a bad value is a ``TargetError`` that says
    whose option it is and which options this target takes.
    """
    declared = {o.name: o for o in target.options}
    out: dict[str, object] = {}
    for key, raw in options.items():
        if raw is None:
            continue
        if key not in declared:
            owners = [t for t in available() if t != target.name and _declares(t, key)]
            whose = f" ({key} is an option of target {', '.join(owners)})" if owners else ""
            takes = ", ".join(declared) or "none"
            raise TargetError(f"target {target.name} has no option {key!r}{whose}; its options: {takes}")
        out[key] = declared[key].value(raw, target.name)
    return out


def _declares(name: str, option: str) -> bool:
    try:
        return any(o.name == option for o in get_target(name).options)
    except TargetError:
        return False


def _stamp(stamp: bool | str | None) -> str | None:
    if not stamp:
        return None
    if isinstance(stamp, str):
        return stamp
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    when = (
        _dt.datetime.fromtimestamp(int(epoch), tz=_dt.UTC)
        if epoch and epoch.isdigit()
        else _dt.datetime.now(tz=_dt.UTC)
    )
    return when.strftime("%Y-%m-%dT%H:%M:%SZ")


def render(
    plan: Plan,
    target: str | Target,
    *,
    program: str | None = None,
    max_lines: int | None = None,
    newline: str | None = None,
    template_dir: str | os.PathLike[str] | None = None,
    stamp: bool | str | None = None,
    **options: Any,
) -> Rendered:
    """Render ``plan`` with ``target``; see :func:`emit`. Also returns the emit stage's warnings."""
    tgt = get_target(target)
    robot = plan.cell.robot
    check_vendor(tgt, robot.vendor, robot.name)
    if newline is not None and newline not in NEWLINES:
        raise TargetError(f"newline must be one of {', '.join(NEWLINES)}, got {newline!r}")
    if max_lines is not None and max_lines < 50:
        raise TargetError(f"max_lines must be at least 50, got {max_lines}")
    source = Path(plan.toolpath.source).name if plan.toolpath.source else "<string>"
    ctx = RenderContext(
        program=program or plan.toolpath.part_name or Path(source).stem or "program",
        max_lines=max_lines if max_lines is not None else tgt.max_lines,
        template_path=environment.search_path(tgt.template_dirs(), tgt.name, template_dir),
        stamp=_stamp(stamp),
        source=source,
        options=check_options(tgt, options),
    )
    texts = tgt.render(plan, ctx)
    nl = NEWLINES[newline] if newline is not None else tgt.newline
    files: dict[str, bytes] = {}
    for name, text in texts.items():
        body = text.replace("\r\n", "\n")
        if nl != "\n":
            body = body.replace("\n", nl)
        try:
            files[name] = body.encode(tgt.encoding)
        except UnicodeEncodeError as err:
            raise TargetError(
                f"{name}: character {body[err.start]!r} cannot be written in {tgt.encoding}"
            ) from None
    return Rendered(files=files, warnings=tuple(ctx.warnings), target=tgt)


def emit(plan: Plan, target: str | Target, **options: Any) -> dict[str, bytes]:
    """The program files for ``plan``: file name -> bytes, in write order (main file first).

    Options: ``program`` (name; default the CL file's part name or stem), ``max_lines`` (split
    size, default the target's), ``newline`` ("lf" | "crlf", default the target's),
    ``template_dir`` (a directory whose files override the built-in templates, also looked up in
    its ``<target>/`` sub-directory), ``stamp`` (True or a text: write a time stamp; default none,
    so output is byte-identical), and the options the target declares (``Target.options``, e.g.
    ``krl_motion`` for ``krl``, ``confl`` for ``rapid``). Raises ``TargetError`` for an unknown
    target, a vendor mismatch, an option the target does not take or a template problem.
    """
    return render(plan, target, **options).files
