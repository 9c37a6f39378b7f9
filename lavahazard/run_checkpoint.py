"""Checkpoints of one running eruption: the whole run state, written atomically.

``lavahazard run`` writes one every ``checkpoint_every`` seconds of wall time (ten minutes by
default), always at a record boundary: between two calls of
:meth:`lavahazard.solver.SPHSolver.advance`, after the recorder has sampled the particles.
``lavahazard run --resume`` rebuilds the solver and the recorder from the scenario, puts the
saved state back and continues the time loop where it stopped, so a resumed run takes the
very steps the uninterrupted one takes and its maps are the same bit for bit (only the
wall-time attributes differ).

What is saved is every attribute of the solver, of its vents' emitter, of the recorder and
of the volume budget's recorder (:class:`lavahazard.budget.VolumeBudget`),
except the few listed in :data:`REBUILT` that the scenario rebuilds unchanged (the terrain's
constant parts, the lava and numerics records, the vents, a cache of kernel constants). The
terrain's elevation is saved, since freezing lava raises it, and so is the emitter's random
generator (its bit-generator state). An attribute of a kind this module does not know stops
the write with a ``TypeError`` naming it, so a state added to the solver later cannot be
silently left out (``tests/test_run_checkpoint.py`` runs every integrator through it).

A checkpoint is one ``.npz`` file (NumPy's zip of arrays, read back without pickle): the
arrays, plus a JSON record of the scalars, the loop's position and a fingerprint of the
scenario. It is written with :func:`lavahazard.io.atomic_output` (a hidden temporary file
next to it, flushed, then moved into place), so a crash, a full disk or a vanished folder
leaves the previous checkpoint or the new one, never half of one. The folder is not
recreated when it has vanished: the write fails with an :class:`~lavahazard.errors.OutputError`
naming the file and the reason.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from ._version import __version__
from .errors import OutputError
from .io import read_archive, write_archive
from .solver import StepCounters
from .sph.neighbours import CellList

__all__ = [
    "CHECKPOINT_EVERY_S",
    "LoopPosition",
    "REBUILT",
    "default_checkpoint_path",
    "fingerprint",
    "read_run_checkpoint",
    "remove_stale_temporaries",
    "restore_state",
    "write_run_checkpoint",
]

_FORMAT = "lavahazard-run-checkpoint-1"

#: Wall time (s) between two checkpoints of ``lavahazard run`` when the command does not say:
#: ten minutes, so a crash costs at most that much of an hours-long eruption, while a
#: checkpoint costs a small share of it: every raster the run keeps, uncompressed, 112 MB
#: written in 0.8 s for a million-node raster with cooling, solidification and two snapshots
#: (0.13 % of ten minutes).
CHECKPOINT_EVERY_S = 600.0

#: Attributes rebuilt from the scenario on resume, per object: unchanged during a run (or, for
#: the integrator object ``steps``, a cache of them; the implicit one's controller is
#: ``grid_step``).
REBUILT = {
    "solver": {
        "terrain", "lava", "numerics", "effects", "emitter", "steps", "reynolds", "_fields",
    },
    "emitter": {"vents"},
    "grid_step": set(),
    "reynolds": set(),
    "recorder": {"terrain"},
    "budget": set(),
}  # fmt: skip


@dataclass(frozen=True)
class LoopPosition:
    """Where the time loop of :func:`lavahazard.simulation.simulate` stands.

    Attributes
    ----------
    stop_index : int
        Index of the output time (in the sorted stops) the loop is heading for.
    last_record : float
        Time (s) of the last record.
    wall_time_s : float
        Wall time (s) the run had spent when the checkpoint was taken.
    """

    stop_index: int
    last_record: float
    wall_time_s: float


def default_checkpoint_path(output: Path) -> Path:
    """The checkpoint next to an output file: ``OUT.nc.checkpoint.npz``."""
    return output.with_name(output.name + ".checkpoint.npz")


def fingerprint(scenario) -> str:
    """Hex SHA-256 of the scenario's values (defaults filled in) and the lavahazard version.

    A checkpoint resumes only the run that wrote it; the run name is left out, since it
    changes no result.
    """
    data = scenario.to_dict()
    data["run"].pop("name", None)
    payload = json.dumps({"scenario": data, "version": __version__}, sort_keys=True, default=str)
    return hashlib.sha256(payload.encode()).hexdigest()


# -- encoding -------------------------------------------------------------------------------


def _scalar(value):
    """A JSON scalar (exact: Python writes floats with their shortest round-trip repr)."""
    if isinstance(value, np.generic):
        return value.item()
    return value


def _plain(value):
    """A JSON-safe copy of ``value`` (nested dicts and lists of scalars), or raise TypeError."""
    if value is None or isinstance(value, (bool, int, float, str, np.generic)):
        return _scalar(value)
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    raise TypeError(type(value).__name__)


def _encode(owner, name, value, arrays):
    """The JSON record of one attribute; its arrays go into ``arrays``."""
    key = f"{owner}.{name}"
    if isinstance(value, np.ndarray):
        arrays[key] = value
        return {"kind": "array"}
    if isinstance(value, np.random.Generator):
        return {"kind": "generator", "state": _plain(value.bit_generator.state)}
    if isinstance(value, StepCounters):
        return {"kind": "counters", "value": _plain(asdict(value))}
    if isinstance(value, CellList):
        fields = {}
        for f in CellList.__slots__:
            v = getattr(value, f)
            if isinstance(v, np.ndarray):
                arrays[f"{key}.{f}"] = v
                fields[f] = None
            else:
                fields[f] = _scalar(v)
        return {"kind": "cells", "value": fields}
    if isinstance(value, tuple) and value and all(isinstance(v, np.ndarray) for v in value):
        for i, v in enumerate(value):
            arrays[f"{key}.{i}"] = v
        return {"kind": "array_tuple", "length": len(value)}
    try:
        plain = _plain(value)
    except TypeError as exc:
        raise TypeError(
            f"the run checkpoint cannot save {key} (a {exc}): add it to the checkpoint's "
            "encoding or to lavahazard.run_checkpoint.REBUILT"
        ) from None
    return {"kind": "tuple" if isinstance(value, tuple) else "value", "value": plain}


def _decode(owner, name, spec, arrays):
    key = f"{owner}.{name}"
    kind = spec["kind"]
    if kind == "array":
        return arrays[key]
    if kind == "generator":
        state = spec["state"]
        bit_generator = getattr(np.random, state["bit_generator"])()
        bit_generator.state = state
        return np.random.Generator(bit_generator)
    if kind == "counters":
        return StepCounters(**spec["value"])
    if kind == "cells":
        v = spec["value"]
        return CellList(
            *(arrays[f"{key}.{f}"] if v[f] is None else v[f] for f in CellList.__slots__)
        )
    if kind == "array_tuple":
        return tuple(arrays[f"{key}.{i}"] for i in range(spec["length"]))
    if kind == "tuple":
        return tuple(spec["value"])
    return spec["value"]


def _objects(solver, recorder, budget=None):
    objects = {
        "solver": solver, "emitter": solver.emitter, "reynolds": solver.reynolds,
        "recorder": recorder,
    }  # fmt: skip
    grid = getattr(solver.steps, "grid", None)
    if grid is not None:  # the implicit step's controller
        objects["grid_step"] = grid
    if budget is not None:
        objects["budget"] = budget
    return objects


def capture_state(solver, recorder, budget=None) -> tuple[dict, dict]:
    """The run state as ``(records, arrays)``: JSON records by attribute, arrays by key."""
    records, arrays = {}, {}
    for owner, obj in _objects(solver, recorder, budget).items():
        rec = {}
        for name, value in vars(obj).items():
            if name in REBUILT[owner]:
                continue
            rec[name] = _encode(owner, name, value, arrays)
        records[owner] = rec
    # freezing lava raises the terrain, which the solver shares with the recorder
    arrays["terrain.elevation"] = solver.terrain.elevation
    return records, arrays


def restore_state(solver, recorder, records: dict, arrays: dict, budget=None) -> None:
    """Put a captured state back into a solver and recorders freshly built from the scenario."""
    for owner, obj in _objects(solver, recorder, budget).items():
        for name, spec in records[owner].items():
            setattr(obj, name, _decode(owner, name, spec, arrays))
    # in place: the solver's terrain arrays are the grid's and the recorder's too
    solver.terrain.elevation[...] = arrays["terrain.elevation"]


# -- files ----------------------------------------------------------------------------------


def write_run_checkpoint(path, scenario, solver, recorder, position: LoopPosition,
                         budget=None) -> Path:  # fmt: skip
    """Write the state of a running eruption atomically.

    Parameters
    ----------
    path : str or os.PathLike
        The checkpoint file (conventionally ``OUT.nc.checkpoint.npz``). Its folder must exist.
    scenario : lavahazard.Scenario
        The scenario that runs (its :func:`fingerprint` is stored).
    solver : lavahazard.solver.SPHSolver
    recorder : lavahazard.recording.GridRecorder
    position : LoopPosition
    budget : lavahazard.budget.VolumeBudget, optional

    Returns
    -------
    pathlib.Path
        The absolute path written.

    Raises
    ------
    OutputError
        If the file cannot be written (full disk, file-size limit, vanished folder, ...);
        a checkpoint already at ``path`` is then left as it was.
    """
    out = Path(os.path.abspath(Path(path).expanduser()))
    records, arrays = capture_state(solver, recorder, budget)
    meta = {
        "format": _FORMAT,
        "fingerprint": fingerprint(scenario),
        "version": __version__,
        "simulated_time_s": solver.t,
        "position": asdict(position),
        "records": records,
    }
    if not out.parent.is_dir():
        raise OutputError(
            f"cannot write the run checkpoint {out}: the folder {out.parent} no longer exists"
        )
    return write_archive(out, arrays, meta, what="run checkpoint")


def remove_stale_temporaries(path) -> list[Path]:
    """Remove the temporary files a killed write of the checkpoint ``path`` left beside it.

    A SIGKILL (or a power cut) inside :func:`write_run_checkpoint` leaves its hidden
    ``.NAME.<id>.tmp.npz`` file; the checkpoint itself is whole. Returns the files removed.
    """
    p = Path(os.path.abspath(Path(path).expanduser()))
    removed = []
    for stale in p.parent.glob(f".{p.name}.*.tmp.npz"):
        stale.unlink(missing_ok=True)
        removed.append(stale)
    return removed


def read_run_checkpoint(path, scenario) -> tuple[dict, dict, LoopPosition, float]:
    """Read a checkpoint written by :func:`write_run_checkpoint` for ``scenario``.

    Returns
    -------
    records, arrays : dict
        For :func:`restore_state`.
    position : LoopPosition
    simulated_time_s : float

    Raises
    ------
    OutputError
        If the file is missing, unreadable, not a run checkpoint, or written by another
        scenario or lavahazard version.
    """
    p = Path(path).expanduser()
    meta, arrays = read_archive(p, file_format=_FORMAT, what="run checkpoint")
    if meta["fingerprint"] != fingerprint(scenario):
        raise OutputError(
            f"{p} was written by another scenario or lavahazard version "
            f"({meta.get('version')}); remove it, or run without --resume to start again"
        )
    t = float(meta["simulated_time_s"])
    if not math.isfinite(t):
        raise OutputError(f"{p}: simulated_time_s = {t} is not a time")
    return meta["records"], arrays, LoopPosition(**meta["position"]), t
