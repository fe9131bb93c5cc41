"""Writing one run's files together: the program, the report, the γ map and the preview page.

Every file is staged under a temporary name in its directory (``postproc.emit.files.Staging``) and
all of them are renamed at the end, so a run that fails on the way leaves none of them behind and
the files of the last good run as they were. A run without a feasible plan writes no program, only
the report, map and preview under their :func:`failed_name` (``part.failed.json``) to show where and
why. Directories a run has to create are recorded in ``created`` so the caller can remove them
again when the run fails.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from postproc.errors import TargetError

#: ``timed(stage, fn)``: run ``fn`` as the stage called ``stage`` (the command times its stages).
Timer = Callable[[str, Callable[[], Any]], Any]


def failed_name(path: str | os.PathLike[str]) -> Path:
    """Where a failed run writes its report or map instead of ``path``: ``report.failed.json``."""
    p = Path(path)
    return p.with_name(f"{p.stem}.failed{p.suffix}")


@dataclass(frozen=True)
class Extras:
    """The files besides the program that the command was asked for (None: not asked for)."""

    report: Path | None = None
    plot: Path | None = None
    preview: Path | None = None

    @classmethod
    def of(cls, report: str | None, plot: str | None, preview: str | None) -> Extras:
        return cls(*(Path(p) if p else None for p in (report, plot, preview)))

    def failed(self) -> Extras:
        """The same files under their :func:`failed_name`."""
        return Extras(*(failed_name(p) if p is not None else None for p in self.paths()))

    def paths(self) -> tuple[Path | None, Path | None, Path | None]:
        return self.report, self.plot, self.preview


@dataclass(frozen=True)
class RunInfo:
    """What the report and the preview say about the run besides the plan."""

    input_name: str  # the CL file as the user named it ("<stdin>" for standard input)
    input_sha256: str
    options: Mapping[str, Any]  # the options of the run, as the report lists them
    stage_seconds: Mapping[str, float]  # the stages' times so far
    warnings: Sequence[str]  # the warnings so far
    source: bytes  # the CL file as read, for the CL line of each point in the preview


def write_outputs(
    program: Mapping[Path, bytes] | None,
    plan: Any,
    extras: Extras,
    info: RunInfo,
    timed: Timer,
    created: list[Path],
) -> list[Path]:
    """Stage the ``program`` files (None: none, e.g. written to standard output) and the
    ``extras`` under temporary names and rename all of them at the end; returns the paths written.
    Missing parent directories are made and appended to ``created``."""
    from postproc.emit.files import Staging

    def make_parent(path: Path) -> Path:
        missing = [d for d in (path.parent, *path.parent.parents) if not d.exists()]
        for d in reversed(missing):
            d.mkdir()
            created.append(d)
        return path

    with Staging() as stage:
        for extra in extras.paths():
            if extra is not None:
                make_parent(extra)
        if program is not None:
            for path in program:
                make_parent(path)
            stage.write_all(program)
        if extras.report is not None:
            from postproc.report.report import build_report, write_report

            report = timed("report", lambda: build_report(
                plan, input_name=info.input_name, input_sha256=info.input_sha256,
                options=dict(info.options), stage_seconds=dict(info.stage_seconds),
                warnings=list(info.warnings),
            ))
            tmp = stage.path(extras.report)
            _named(extras.report, tmp, lambda: write_report(report, tmp))
        if extras.plot is not None:
            from postproc.report.plot import write_plot

            tmp_plot = stage.path(extras.plot)
            _named(extras.plot, tmp_plot, lambda: timed("plot", lambda: write_plot(plan, tmp_plot)))
        if extras.preview is not None:
            from postproc.report.preview import write_preview

            text = info.source.decode("utf-8", errors="replace")
            tmp_page = stage.path(extras.preview)
            _named(extras.preview, tmp_page, lambda: timed("preview", lambda: write_preview(
                plan, tmp_page, source_text=text)))
        written = stage.commit()
    return written


def _named(final: Path, tmp: Path, write: Callable[[], Any]) -> None:
    """Run ``write`` (which writes ``tmp``); an error writing it (a full disk, a size limit) names
    ``final``, not the temporary file."""
    try:
        write()
    except OSError as err:
        raise OSError(err.errno, err.strerror or str(err), str(final)) from None
    except TargetError as err:
        raise TargetError(str(err).replace(str(tmp), str(final))) from None
