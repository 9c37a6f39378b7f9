"""Exceptions and warnings a user can meet.

Every error a user can cause is one of these, and its message names the offending
file, key or value and the accepted range.
"""

__all__ = [
    "LavaHazardError",
    "ScenarioError",
    "ScenarioProblems",
    "TerrainError",
    "SolverError",
    "OutputError",
    "MissingDependencyError",
    "LavaHazardWarning",
    "caused_by",
]


def caused_by(exc: BaseException | None, kind: type[BaseException]) -> bool:
    """Tell whether ``exc`` is, or was raised while handling or because of, a ``kind``.

    Follows ``__cause__`` and ``__context__``: an exception raised while Numba code calls back
    into Python (to load its cache or unpickle a constant, say) surfaces as a ``SystemError``
    whose cause is the original one (a ``KeyboardInterrupt``, a timeout).
    """
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, kind):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


class LavaHazardError(Exception):
    """Base class of every lavahazard error."""


class ScenarioError(LavaHazardError, ValueError):
    """A scenario file or value is invalid (names the file, key, value and range)."""


class ScenarioProblems:
    """Collects the problems of one scenario (or ensemble) file, to report them all at once.

    ``add(message)`` keeps one; ``raise_if_any()`` raises one :class:`ScenarioError` listing
    them, each line prefixed with ``source`` (the file's path).
    """

    def __init__(self, source: str):
        self.source = source
        self.lines: list[str] = []

    def add(self, message: str) -> None:
        """Keep one problem's message."""
        self.lines.append(message)

    def raise_if_any(self) -> None:
        """Raise a :class:`ScenarioError` with every problem kept, if there is any."""
        if self.lines:
            raise ScenarioError("\n".join(f"{self.source}: {m}" for m in self.lines))


class TerrainError(LavaHazardError, ValueError):
    """A terrain (DEM) is missing, malformed or unusable."""


class SolverError(LavaHazardError, RuntimeError):
    """The solver cannot go on (time-step collapse, non-finite state); says where and why."""


class OutputError(LavaHazardError, OSError):
    """An output path cannot be written."""


class MissingDependencyError(LavaHazardError, ImportError):
    """An optional dependency is not installed; the message names the extra that brings it."""


class LavaHazardWarning(UserWarning):
    """Something the user should know that does not stop the run."""


def non_finite_message(t, particle, n, x, y, thickness, what="velocity") -> str:
    """The :class:`SolverError` message of a state that went non-finite."""
    return (
        f"the solver went non-finite at t = {t:.6g} s: particle {particle} of {n}, at "
        f"({x:.2f}, {y:.2f}) m with thickness {thickness:.3g} m, has a non-finite {what}; "
        "no maps are written. Lower [numerics] cfl or c_diff, or check the lava's properties"
    )
