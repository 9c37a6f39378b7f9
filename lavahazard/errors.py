"""Exceptions and warnings a user can meet.

Every error a user can cause is one of these, and its message names the offending
file, key or value and the accepted range.
"""

__all__ = [
    "LavaHazardError",
    "ScenarioError",
    "TerrainError",
    "SolverError",
    "OutputError",
    "MissingDependencyError",
    "LavaHazardWarning",
]


class LavaHazardError(Exception):
    """Base class of every lavahazard error."""


class ScenarioError(LavaHazardError, ValueError):
    """A scenario file or value is invalid (names the file, key, value and range)."""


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
