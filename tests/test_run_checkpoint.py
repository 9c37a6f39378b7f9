"""Checkpoints of one run (:mod:`lavahazard.run_checkpoint`): resume, crashes, full disks.

A resumed run must give the uninterrupted run's maps bit for bit. The in-process tests stop a
run at a chosen record boundary right after its checkpoint is written; the command-line tests
kill a real ``lavahazard run`` with SIGKILL at a random moment, and make writes fail at the
operating-system level (a full tmpfs mounted in a private namespace, ``ENOSPC``; a file-size
limit, ``RLIMIT_FSIZE``, which turns a write past it into ``EFBIG``; a removed folder), not
through a mock of the writer.
"""

import random
import resource
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import lavahazard as lh
from lavahazard import simulation
from lavahazard.cli import CHECKPOINT_EVERY_MIN, EXIT_USER_ERROR
from lavahazard.errors import OutputError
from lavahazard.io import open_result
from lavahazard.recording import GridRecorder
from lavahazard.run_checkpoint import (
    CHECKPOINT_EVERY_S,
    LoopPosition,
    read_run_checkpoint,
    write_run_checkpoint,
)

ROOT = Path(__file__).resolve().parents[1]
LAVAHAZARD = [sys.executable, "-m", "lavahazard.cli"]

#: A vent on a plane, cooling and freezing into the terrain: every kind of state a run carries
#: (particles, vent backlog, candidate queues and generator, deposit, raised terrain, records).
SCENE = """
[run]
name = "resume"
duration = {duration}
output_times = [200.0, 400.0]
seed = 3

[terrain]
kind = "plane"
shape = [81, 81]
spacing = 5.0

[lava]
viscosity = 1.0e4
solidus_temperature = 1415.0

[physics]
effects = {effects}

[[vents]]
x = 200.0
y = 300.0
radius = 6.0
effusion_rate = 4.0

[numerics]
particle_spacing = 2.5
integrator = "{integrator}"
{numerics}

[output]
record_interval = 5.0
"""

#: Attributes that measure the machine, not the eruption.
WALL_ATTRS = {"wall_time_s", "solver_wall_time_s", "history"}


def _scene(tmp_path, duration=600.0, integrator="euler", numerics="", effects=None):
    effects = effects or ["cooling", "solidification"]
    path = tmp_path / f"scene_{integrator}.toml"
    path.write_text(
        SCENE.format(
            duration=duration,
            integrator=integrator,
            numerics=numerics,
            effects="[" + ", ".join(f'"{e}"' for e in effects) + "]",
        )  # fmt: skip
    )
    return path


def assert_same_results(a, b):
    """Every variable and coordinate equal bit for bit (NaN where NaN); every attribute but
    the wall-time ones equal."""
    assert set(a.variables) == set(b.variables)
    for name in a.variables:
        va, vb = a[name].values, b[name].values
        if np.issubdtype(va.dtype, np.floating):
            assert np.array_equal(va, vb, equal_nan=True), name
        else:
            assert np.array_equal(va, vb), name
    assert set(a.attrs) == set(b.attrs)
    for key in set(a.attrs) - WALL_ATTRS:
        assert a.attrs[key] == b.attrs[key], key


class _Stop(Exception):
    """Stands for a crash right after a checkpoint."""


def _stop_after_checkpoint(monkeypatch, k):
    """Make a run stop right after its ``k``-th checkpoint is written."""
    written = []
    original = simulation._Checkpointer.__call__

    def call(self, stop_index, last_record):
        original(self, stop_index, last_record)
        written.append(self.solver.t)
        if len(written) == k:
            raise _Stop

    monkeypatch.setattr(simulation._Checkpointer, "__call__", call)
    return written


@pytest.mark.parametrize(
    "integrator, numerics, effects",
    [
        ("euler", "", None),
        ("heun", "", None),
        ("euler", "", ["cooling", "solidification", "crust", "heat_diffusion",
                       "temperature_viscosity", "bingham"]),
        ("implicit", 'implicit_step = "newton"', None),
        ("implicit", 'implicit_step = "picard"', None),
    ],
    ids=["euler", "heun", "euler-every-heat-effect", "implicit-newton", "implicit-picard"],
)  # fmt: skip
def test_resumed_run_equals_the_uninterrupted_one(tmp_path, monkeypatch, integrator, numerics,
                                                  effects):  # fmt: skip
    """Stopped right after the checkpoint of its 37th record boundary and resumed, a run gives
    the uninterrupted run's maps and attributes bit for bit, for every integrator."""
    sc = lh.Scenario.from_toml(_scene(tmp_path, 600.0, integrator, numerics, effects))
    whole = lh.simulate(sc)
    ck = tmp_path / "run.checkpoint.npz"
    with monkeypatch.context() as m:
        written = _stop_after_checkpoint(m, 37)
        with pytest.raises(_Stop):
            lh.simulate(sc, checkpoint=ck, checkpoint_every=0.0)
    t_ck = written[-1]
    assert 0.0 < t_ck < 600.0
    _, _, position, t_read = read_run_checkpoint(ck, sc)
    assert t_read == t_ck and position.last_record == t_ck
    resumed = lh.simulate(sc, checkpoint=ck, resume=True, checkpoint_every=1e9)
    assert_same_results(whole, resumed)
    assert whole.attrs["n_steps"] > 37


def test_a_state_the_checkpoint_does_not_know_stops_the_write(tmp_path):
    """An attribute of an unknown kind on the solver is named, not silently left out."""
    sc = lh.Scenario.from_toml(_scene(tmp_path))
    solver, _, _ = simulation.build_solver(sc)
    recorder = GridRecorder(solver.terrain)
    solver._surprise = object()
    with pytest.raises(TypeError, match=r"solver\._surprise"):
        write_run_checkpoint(tmp_path / "c.npz", sc, solver, recorder, LoopPosition(0, 0.0, 0.0))
    assert not (tmp_path / "c.npz").exists()


def test_a_checkpoint_resumes_only_its_own_scenario(tmp_path, monkeypatch):
    sc = lh.Scenario.from_toml(_scene(tmp_path))
    ck = tmp_path / "run.checkpoint.npz"
    with monkeypatch.context() as m:
        _stop_after_checkpoint(m, 2)
        with pytest.raises(_Stop):
            lh.simulate(sc, checkpoint=ck, checkpoint_every=0.0)
    other = sc.with_overrides(["lava.viscosity=2e4"])
    with pytest.raises(OutputError, match=r"run\.checkpoint\.npz was written by another scenario"):
        lh.simulate(other, checkpoint=ck, resume=True)


def test_the_default_interval_is_declared_once_in_minutes_and_seconds():
    assert CHECKPOINT_EVERY_MIN * 60.0 == CHECKPOINT_EVERY_S


# --------------------------------------------------------------------------------------
# The command line: SIGKILL, a file-size limit, a vanished folder
# --------------------------------------------------------------------------------------


def _hidden(folder):
    return sorted(p.name for p in Path(folder).iterdir() if p.name.startswith("."))


def _run(args, preexec_fn=None, timeout=300):
    return subprocess.run(
        [*LAVAHAZARD, "run", *map(str, args)], capture_output=True, text=True, cwd=ROOT,
        timeout=timeout, preexec_fn=preexec_fn,
    )  # fmt: skip


def _killed_run(scene, out, ck, rng):
    """Start ``lavahazard run`` with a checkpoint at every record; SIGKILL it at a random
    moment after its first checkpoint exists. Return the delay used (s)."""
    proc = subprocess.Popen(
        [*LAVAHAZARD, "run", str(scene), "-o", str(out), "--checkpoint", str(ck),
         "--checkpoint-every", "0.002", "-q"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 240.0
        while not ck.exists():
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline
            time.sleep(0.02)
        delay = rng.uniform(0.0, 2.0)
        time.sleep(delay)
        proc.send_signal(signal.SIGKILL)
        proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == -signal.SIGKILL
    return delay


@pytest.fixture(scope="module")
def killed(tmp_path_factory):
    """An uninterrupted CLI run, and the same run killed with SIGKILL after a checkpoint."""
    tmp = tmp_path_factory.mktemp("killed")
    scene = _scene(tmp, duration=1800.0)
    whole = tmp / "whole.nc"
    done = _run([scene, "-o", whole, "-q"])
    assert done.returncode == 0, done.stderr
    seed = random.randrange(1 << 30)
    rng = random.Random(seed)
    out, ck = tmp / "run" / "out.nc", tmp / "run" / "out.nc.checkpoint.npz"
    out.parent.mkdir()
    delay = _killed_run(scene, out, ck, rng)
    assert not out.exists(), f"the run ended before the kill (seed {seed}, delay {delay:.2f} s)"
    return dict(scene=scene, whole=open_result(whole), out=out, ck=ck, seed=seed, delay=delay)


def test_sigkill_then_resume_gives_the_uninterrupted_results(killed, tmp_path):
    """``lavahazard run`` killed at a random moment (after its first checkpoint) and run again
    with --resume writes the uninterrupted run's file, every variable bit for bit; the
    checkpoint, and any temporary file the kill left, is removed once the output is written."""
    run = tmp_path / "run"
    shutil.copytree(killed["out"].parent, run)
    ck = run / killed["ck"].name
    sc = lh.Scenario.from_toml(killed["scene"])
    _, _, _, t_ck = read_run_checkpoint(ck, sc)
    assert 0.0 < t_ck < 1800.0, (killed["seed"], killed["delay"])
    out = run / "out.nc"
    res = _run([killed["scene"], "-o", out, "--checkpoint", ck, "--resume"])
    assert res.returncode == 0, res.stderr
    assert f"resuming from {ck}" in res.stdout
    assert_same_results(killed["whole"], open_result(out))
    assert not ck.exists() and _hidden(run) == []


def _file_size_limit(limit):
    def apply():
        # a write past the limit fails with EFBIG instead of killing the process with SIGXFSZ
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return apply


def test_a_checkpoint_that_cannot_be_written_keeps_the_last_good_one(killed, tmp_path):
    """Resumed under a file-size limit smaller than a checkpoint, the run stops at its next
    checkpoint with a one-line error (exit 2); the previous checkpoint is byte for byte
    what it was, no temporary file is left, no output written; resumed again without the
    limit, the run still ends in the uninterrupted results."""
    run = tmp_path / "run"
    shutil.copytree(killed["out"].parent, run)
    for name in _hidden(run):  # a kill inside a write may leave its temporary file
        (run / name).unlink()
    ck, out = run / killed["ck"].name, run / "out.nc"
    before = ck.read_bytes()
    args = [killed["scene"], "-o", out, "--checkpoint", ck, "--resume", "-q"]
    res = _run([*args, "--checkpoint-every", "0"], preexec_fn=_file_size_limit(len(before) // 2))
    assert res.returncode == EXIT_USER_ERROR, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith(f"error: cannot write the run checkpoint to {ck}: [Errno 27]")
    assert "is kept: --resume continues from it" in lines[0]
    assert ck.read_bytes() == before
    assert _hidden(run) == [] and not out.exists()
    res = _run(args)
    assert res.returncode == 0, res.stderr
    assert_same_results(killed["whole"], open_result(out))


def _namespaces_work():
    if shutil.which("unshare") is None:
        return False
    probe = subprocess.run(
        ["unshare", "-rm", "sh", "-c", "mount -t tmpfs -o size=64k tmpfs /mnt"],
        capture_output=True,
    )  # fmt: skip
    return probe.returncode == 0


def test_a_full_filesystem_keeps_the_last_good_checkpoint(killed, tmp_path):
    """On a real full disk: a tmpfs of 1.5 checkpoints' size, mounted in a private mount
    namespace (``unshare -rm``, no root needed, nothing mounted outside the test's process),
    holding the killed run's checkpoint. Resumed there, the run's next checkpoint fails with
    ENOSPC: a one-line error, exit 2; the checkpoint is byte for byte the one before and
    nothing else is left on the filesystem."""
    if not _namespaces_work():
        pytest.skip("no unprivileged user and mount namespaces here (unshare -rm)")
    src = killed["ck"]
    mnt = tmp_path / "mnt"
    mnt.mkdir()
    size = (3 * src.stat().st_size // 2) // 4096 * 4096
    script = f"""
mount -t tmpfs -o size={size} tmpfs {mnt} || exit 99
cp {src} {mnt}/out.nc.checkpoint.npz
{sys.executable} -m lavahazard.cli run {killed["scene"]} -o {mnt}/out.nc --resume -q \
    --checkpoint-every 0 2> {tmp_path}/stderr.txt
echo "rc=$?"
cmp -s {src} {mnt}/out.nc.checkpoint.npz && echo "checkpoint unchanged"
ls -A {mnt}
"""
    res = subprocess.run(
        ["unshare", "-rm", "bash", "-c", script], capture_output=True, text=True, cwd=ROOT,
        timeout=300,
    )  # fmt: skip
    out = res.stdout.split()
    stderr = (tmp_path / "stderr.txt").read_text()
    assert f"rc={EXIT_USER_ERROR}" in out, (res.stdout, res.stderr, stderr)
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert "cannot write the run checkpoint" in lines[0] and "[Errno 28]" in lines[0], lines
    assert "is kept: --resume continues from it" in lines[0]
    assert "checkpoint unchanged" in res.stdout
    assert out[-1] == "out.nc.checkpoint.npz" and out[-2] == "unchanged", res.stdout


def test_an_output_that_cannot_be_written_keeps_the_checkpoint(killed, tmp_path):
    """A full disk at the final write (a file-size limit below the NetCDF file's size): a
    one-line error, exit 2, no output and no temporary file; the checkpoint is kept."""
    run = tmp_path / "run"
    shutil.copytree(killed["out"].parent, run)
    for name in _hidden(run):
        (run / name).unlink()
    ck, out = run / killed["ck"].name, run / "out.nc"
    before = ck.read_bytes()
    res = _run(
        [killed["scene"], "-o", out, "--checkpoint", ck, "--resume", "-q",
         "--checkpoint-every", "1000"],
        preexec_fn=_file_size_limit(20_000),
    )  # fmt: skip
    assert res.returncode == EXIT_USER_ERROR, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: cannot write {out}"), res.stderr
    assert ck.read_bytes() == before
    assert _hidden(run) == [] and not out.exists()


def test_a_vanished_output_folder_is_a_clear_error(tmp_path):
    """The output folder removed while the run goes on: the next checkpoint fails with a
    one-line error naming it (exit 2); the folder is not silently recreated."""
    scene = _scene(tmp_path, duration=1800.0)
    folder = tmp_path / "results"
    folder.mkdir()
    out, ck = folder / "out.nc", folder / "out.nc.checkpoint.npz"
    proc = subprocess.Popen(
        [*LAVAHAZARD, "run", str(scene), "-o", str(out), "--checkpoint-every", "0.002", "-q"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 240.0
        while not ck.exists():
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline
            time.sleep(0.02)
        shutil.rmtree(folder)
        _, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == EXIT_USER_ERROR, stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert f"cannot write the run checkpoint {ck}: the folder {folder} no longer exists" in lines[0]
    assert not folder.exists()


def test_without_a_checkpoint_resume_starts_from_the_beginning(tmp_path):
    sc = lh.Scenario.from_toml(_scene(tmp_path, duration=400.0))
    a = lh.simulate(sc)
    b = lh.simulate(sc, checkpoint=tmp_path / "none.npz", resume=True)
    assert_same_results(a, b)
    assert not (tmp_path / "none.npz").exists()  # a run of a few seconds: no checkpoint due


@pytest.mark.parametrize("integrator", ["euler", "heun", "implicit"])
def test_the_run_state_does_not_grow_with_the_steps(integrator):
    """The memory a run keeps, measured as its whole checkpointed state (every attribute of the
    solver, emitter, recorder and budget), is the same after 10x more steps of a fixed body of
    lava (80 particles, steps capped at 0.01 s): within 1 kB, the digits of the counters.
    ``benchmarks/bench_memory.py`` measures the process's peak RSS (flat from 1e4 to 1e6 steps)."""
    import json

    from lavahazard.budget import VolumeBudget
    from lavahazard.run_checkpoint import capture_state

    data = {
        "run": {"duration": 1e6, "output_times": []},
        "terrain": {"kind": "flat", "shape": [61, 61], "spacing": 2.0},
        "lava": {"viscosity": 1.0e5},
        "initial": {"shape": "cylinder", "x": 60.0, "y": 60.0, "radius": 10.0, "thickness": 2.0},
        "numerics": {"particle_spacing": 2.0, "max_dt": 0.01, "integrator": integrator},
    }
    solver, _, _ = simulation.build_solver(lh.Scenario.from_dict(data))
    recorder = GridRecorder(solver.terrain, 0.1, [], temperature=False)
    budget = VolumeBudget([], solver.terrain.elevation.shape)

    def size():
        records, arrays = capture_state(solver, recorder, budget)
        return sum(a.nbytes for a in arrays.values()) + len(json.dumps(records))

    steps = 200 if integrator == "implicit" else 2000
    solver.advance(1e9, max_steps=steps)
    recorder.record(solver.t, solver)
    before = size()
    solver.advance(1e9, max_steps=10 * steps)
    recorder.record(solver.t, solver)
    assert solver.counters.n_steps == 11 * steps and solver.n == 80
    assert abs(size() - before) < 1000
