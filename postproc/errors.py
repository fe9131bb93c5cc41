"""The one exception tree of postproc.

::

    PostprocError                 anything postproc refuses, with a message a user can act on
    ├── ClsfSyntaxError           the CL file does not parse: file:line:col, expected/found, caret
    ├── ClsfError                 the CL file parses but means something impossible (line given)
    ├── CellError                 a cell file or robot description is invalid (file and key path)
    ├── RobotModelError           a user URDF is not a 6R ortho-parallel arm with a spherical wrist
    ├── UnreachableError          no feasible plan: the CL points, their source lines and reasons
    ├── PlacementError            ``postproc place`` found no placement within the bounds that makes
    │                             the path feasible: the best one, and which bound binds
    ├── UnsafeMotionError         the motion checker refuses the program: the move, its CL line and
    │                             the distances (off the CL path, into the keep-out volume)
    ├── ResourceError             the run would need more memory than the machine has (refused
    │                             before allocating: the estimate and the option to change)
    └── TargetError               unknown target, vendor mismatch, template problem, output problem

    PostprocWarning (UserWarning) something the user should know but that does not stop the run
                                  (estimated joint stiffness, tool axis collinear with A6, ...)

The stages raise these only at their boundaries; inside the numerics infeasibility is data
(NaN rows, masks, reason codes). The CLI maps every ``PostprocError`` to exit status 1 and prints
``str(error)`` without a traceback.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any


class PostprocError(Exception):
    """Base class of every error postproc raises on purpose."""


class ClsfSyntaxError(PostprocError):
    """The CL file does not follow the grammar.

    ``str(err)`` is ``file:line:col: expected ..., found ...`` followed by the offending source
    line and a caret under the column.
    """

    def __init__(
        self, file: str, line: int, column: int, message: str, context: str = ""
    ) -> None:
        self.file = file
        self.line = line
        self.column = column
        self.message = message
        self.context = context
        text = f"{file}:{line}:{column}: {message}"
        if context:
            caret = " " * max(column - 1, 0) + "^"
            text = f"{text}\n    {context}\n    {caret}"
        super().__init__(text)


class ClsfError(PostprocError):
    """A CL record is well formed but its meaning is invalid (bad axis, bad arc, ...).

    ``str(err)`` is ``file:line:col: message``, followed by the source line and a caret under the
    column when the line is known (the column is that of the offending word, else of the record).
    """

    def __init__(
        self, file: str, line: int, message: str, column: int | None = None, context: str = ""
    ) -> None:
        self.file = file
        self.line = line
        self.column = column
        self.message = message
        self.context = context
        where = f"{file}:{line}" if column is None else f"{file}:{line}:{column}"
        text = f"{where}: {message}"
        if context and column is not None:
            text = f"{text}\n    {context}\n    {' ' * max(column - 1, 0)}^"
        super().__init__(text)


class CellError(PostprocError):
    """A cell file (TOML) or a robot data file is invalid.

    ``str(err)`` is ``file: key.path: message``.
    """

    def __init__(self, file: str, key: str, message: str) -> None:
        self.file = file
        self.key = key
        self.message = message
        super().__init__(f"{file}: {key}: {message}" if key else f"{file}: {message}")


class RobotModelError(PostprocError):
    """A robot description (URDF) cannot be used: names the test that failed."""


@dataclass(frozen=True)
class InfeasiblePoint:
    """One CL point for which no γ works, and why."""

    index: int  # 0-based motion index in the ToolPath
    line: int  # 1-based source line of the CL record
    reason: str  # e.g. "joint A5 within 10.0° of singularity for every γ"


class UnreachableError(PostprocError):
    """No feasible plan exists. Lists the first offending points and counts all of them.

    ``plan``, when the optimiser could evaluate the path, is an infeasible ``Plan`` (NaN γ, q and κ,
    the γ map with its reason codes), so that the CLI can still draw where the path fails.
    ``hint``: where the path lies in the robot base and what to do (appended to the message).
    """

    def __init__(
        self,
        points: Sequence[InfeasiblePoint],
        total: int,
        file: str = "",
        shown: int = 5,
        plan: Any = None,
        hint: str = "",
    ) -> None:
        self.points = tuple(points)
        self.total = total
        self.file = file
        self.plan = plan
        self.hint = hint
        first = "; ".join(
            f"point {p.index + 1} (line {p.line}): {p.reason}" for p in self.points[:shown]
        )
        more = " ..." if total > shown else ""
        prefix = f"{file}: " if file else ""
        noun = "point" if total == 1 else "points"
        count = f"{total:,}".replace(",", " ")
        tail = f"; {hint}" if hint else ""
        super().__init__(f"{prefix}{count} {noun} infeasible; first: {first}{more}{tail}")


class PlacementError(PostprocError):
    """No placement within the cell's ``[placement]`` bounds makes the path feasible (or none that
    the search found passes a full run): says how close the best came and which bound binds."""


class UnsafeMotionError(PostprocError):
    """The program would leave the CL path beyond the tolerance, move a joint move into the
    keep-out volume, or lose its configuration along a linear move (``postproc.motion.check``).

    ``violations`` are the checker's messages (each names the move, its CL motion and source line
    and the distances); ``str(err)`` shows the first few and the count.
    """

    def __init__(self, violations: Sequence[str], file: str = "", shown: int = 3) -> None:
        self.violations = tuple(violations)
        self.file = file
        prefix = f"{file}: " if file else ""
        n = len(self.violations)
        noun = "motion violates" if n == 1 else "motions violate"
        more = f"; ... ({n - shown} more)" if n > shown else ""
        super().__init__(
            f"{prefix}unsafe program, nothing written: {n} {noun} the motion check: "
            + "; ".join(self.violations[:shown])
            + more
        )


class ResourceError(PostprocError):
    """A run that would need more memory than the machine has, refused before it allocates."""


class TargetError(PostprocError):
    """An output target cannot be used or cannot write its program."""


class PostprocWarning(UserWarning):
    """A warning postproc gives on purpose (``warnings.warn(..., PostprocWarning)``); the CLI prints
    each distinct one once."""
