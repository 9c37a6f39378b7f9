"""lavahazard: lava-flow hazard assessment with a Numba SPH shallow-layer solver on Landlab terrain.

The public surface: :class:`Scenario` (a validated TOML scenario), :func:`simulate` (one
eruption -> an xarray Dataset), :func:`footprint_fit` (score against a mapped flow),
:func:`export_raster` (one map as a GeoTIFF or ESRI ASCII grid), :func:`run_ensemble`,
:class:`LavaFlowSPH` and the exceptions of :mod:`lavahazard.errors`. The heavy modules
(Numba kernels, Landlab) load on first use, so ``import lavahazard`` and
``lavahazard --help`` stay fast.
"""

from importlib import import_module

from ._version import __version__
from .errors import (
    LavaHazardError,
    MissingDependencyError,
    OutputError,
    ScenarioError,
    SolverError,
    TerrainError,
)

#: public name -> module that defines it (imported on first access)
_LAZY = {
    "Scenario": "scenario",
    "simulate": "simulation",
    "footprint_fit": "compare",
    "export_raster": "export",
    "run_ensemble": "ensemble",
    "LavaFlowSPH": "component",
}

__all__ = [
    "__version__",
    "Scenario",
    "simulate",
    "footprint_fit",
    "export_raster",
    "run_ensemble",
    "LavaFlowSPH",
    "LavaHazardError",
    "ScenarioError",
    "TerrainError",
    "SolverError",
    "OutputError",
    "MissingDependencyError",
]


def __getattr__(name):
    if name in _LAZY:
        value = getattr(import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'lavahazard' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
