"""Benchmark of the Monte Carlo ensembles: scaling, overhead, memory, compile time.

    .venv/bin/python benchmarks/bench_ensemble.py            # about 8 minutes on 2 cores
    .venv/bin/python benchmarks/bench_ensemble.py --quick    # about 2 minutes, smaller runs
    .venv/bin/python benchmarks/bench_ensemble.py --quick --set numerics.max_dt=60

Measures, on ``scenarios/stratovolcano_hazard.toml`` as shipped (the real use: whole
eruptions of days on the cone, crust and Picard step, 20 m particles; a member takes seconds):

1. **Compile once per worker**: a fresh process runs four members, once with an empty Numba
   cache (every kernel compiled) and once with the cache filled (kernels loaded); the first
   member's extra time is the per-process cost, the others are the per-member cost.
2. **Parallel efficiency**, 2 workers against 1: ``T(1) / (2 T(2))`` for the same members,
   both with warm processes (the steady state of a long ensemble), and the cold figure that
   includes starting the ``LocalCluster``.
3. **Overhead** of the driver (drawing members, building their scenarios, folding results in,
   checkpoints) against the members' own compute time.
4. **Peak memory** of a serial run of many members against few (a fresh process each; the
   driver and the simulations share that process, so this is the whole footprint).

Prints a Markdown table (and ``--json FILE`` writes the numbers). The machine and its load
are printed with them: timings on a shared machine are only as good as its quietness.
"""

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "stratovolcano_hazard.toml"
PYTHON = sys.executable
MEMORY_MEMBERS = (10, 60)  # members of the two memory runs (and (4, 16) with --quick)


def machine() -> dict:
    import numba

    import lavahazard
    from lavahazard.accuracy_sweep.report import cpu_model

    return {
        "cpu": cpu_model(),
        "cores": len(os.sched_getaffinity(0))
        if hasattr(os, "sched_getaffinity")
        else os.cpu_count(),
        "python": platform.python_version(),
        "numba": numba.__version__,
        "lavahazard": lavahazard.__version__,
        "load_average_1min_at_start": os.getloadavg()[0],
    }


def run_python(code: str, env=None) -> dict:
    """Run ``code`` in a fresh interpreter; it prints one JSON line last."""
    out = subprocess.run(
        [PYTHON, "-c", textwrap.dedent(code)],
        cwd=ROOT,
        env={**os.environ, **(env or {})},
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


# --------------------------------------------------------------------------------------------
# 1. compile / load once per process
# --------------------------------------------------------------------------------------------

MEMBERS_IN_A_FRESH_PROCESS = """
import json, time
t0 = time.perf_counter()
from lavahazard.ensemble import load_scenario, MemberSampler, run_member
sampler = MemberSampler(load_scenario({path!r}, {overrides!r}))
setup = time.perf_counter() - t0
runs = [run_member(k, sampler.member(k)) for k in range(4)]
print(json.dumps({{"import_and_setup_s": setup, "import_solver_s": runs[0].import_s,
                  "member_s": [r.wall_time_s for r in runs]}}))
"""


def compile_times(overrides) -> dict:
    code = MEMBERS_IN_A_FRESH_PROCESS.format(path=str(SCENARIO), overrides=list(overrides))
    with tempfile.TemporaryDirectory() as cache:
        cold = run_python(code, env={"NUMBA_CACHE_DIR": cache})
        warm = run_python(code, env={"NUMBA_CACHE_DIR": cache})  # now the cache is filled
    out = {}
    for name, r in (("empty_cache", cold), ("filled_cache", warm)):
        first, later = r["member_s"][0], r["member_s"][1:]
        out[name] = {
            "first_member_s": first,
            "later_members_s": later,
            # the later members are other eruptions: compare with their mean
            "first_extra_s": first - sum(later) / len(later),
            "import_solver_s": r["import_solver_s"],
        }
    return out


# --------------------------------------------------------------------------------------------
# 2-3. parallel efficiency and overhead
# --------------------------------------------------------------------------------------------


def scaling(members: int, overrides) -> dict:
    from distributed import Client, LocalCluster

    from lavahazard.ensemble import load_scenario, run_ensemble

    sc = load_scenario(SCENARIO, [*overrides, f"ensemble.members={members}"])
    warmup = load_scenario(SCENARIO, [*overrides, "ensemble.seed=1", "ensemble.members=4"])
    out = {}
    # serial, warm: this process has imported and loaded everything
    run_ensemble(warmup, workers=1)
    t = time.perf_counter()
    serial = run_ensemble(sc, workers=1)
    out["serial_wall_s"] = time.perf_counter() - t
    out["serial_compute_s"] = float(serial.attrs["member_compute_time_s"])
    out["serial_driver_s"] = sum(
        float(serial.attrs[k])
        for k in ("driver_sampling_time_s", "driver_aggregation_time_s", "maps_time_s")
    )
    # two warm workers
    with (
        LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        Client(cluster) as client,
    ):
        run_ensemble(warmup, client=client)
        t = time.perf_counter()
        two = run_ensemble(sc, client=client)
        out["two_warm_wall_s"] = time.perf_counter() - t
    out["two_warm_compute_s"] = float(two.attrs["member_compute_time_s"])
    # two workers from cold: run_ensemble starts and stops its own LocalCluster
    t = time.perf_counter()
    cold = run_ensemble(sc, workers=2)
    out["two_cold_wall_s"] = time.perf_counter() - t
    out["two_cold_first_in_process"] = int(cold.attrs["member_first_in_process_count"])
    out["two_cold_first_member_s"] = float(cold.attrs["member_first_in_process_mean_s"])
    out["two_cold_later_member_s"] = float(cold.attrs["member_later_in_process_mean_s"])
    same = all(
        (serial[v].fillna(-1) == two[v].fillna(-1)).all()
        and (serial[v].fillna(-1) == cold[v].fillna(-1)).all()
        for v in ("inundation_probability", "arrival_time_quantile", "mean_thickness")
    )
    out["identical_maps_1_vs_2_workers"] = bool(same)
    out["efficiency_warm"] = out["serial_wall_s"] / (2 * out["two_warm_wall_s"])
    out["efficiency_cold"] = out["serial_wall_s"] / (2 * out["two_cold_wall_s"])
    # the same work, measured by the members themselves: does a member slow down in parallel?
    out["member_slowdown_in_parallel"] = out["two_warm_compute_s"] / out["serial_compute_s"]
    out["overhead_serial"] = (out["serial_wall_s"] - out["serial_compute_s"]) / out[
        "serial_compute_s"
    ]
    out["driver_share_serial"] = out["serial_driver_s"] / out["serial_compute_s"]
    out["overhead_two_warm"] = (2 * out["two_warm_wall_s"] - out["two_warm_compute_s"]) / out[
        "two_warm_compute_s"
    ]
    return out


# --------------------------------------------------------------------------------------------
# 4. memory
# --------------------------------------------------------------------------------------------

PEAK_MEMORY = """
import json, resource
from lavahazard.ensemble import load_scenario, run_ensemble
sc = load_scenario({path!r}, {overrides!r})
ds = run_ensemble(sc, workers=1, checkpoint={checkpoint!r}, checkpoint_every=10)
print(json.dumps({{"peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                  "aggregate_mib": int(ds.attrs["aggregate_bytes"]) / 2**20,
                  "members": int(ds.attrs["members_completed"]),
                  "checkpoint_s": float(ds.attrs["driver_checkpoint_time_s"]),
                  "compute_s": float(ds.attrs["member_compute_time_s"])}}))
"""


def peak_memory(counts, overrides) -> dict:
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for n in counts:
            code = PEAK_MEMORY.format(
                path=str(SCENARIO),
                overrides=[*overrides, f"ensemble.members={n}"],
                checkpoint=str(Path(tmp) / f"c{n}.npz"),
            )
            out[n] = run_python(code)
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer members")
    parser.add_argument("--members", type=int, default=None, help="members of the scaling runs")
    parser.add_argument("--json", type=Path, help="also write the numbers to this file")
    parser.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE",
        help="scenario override, as `lavahazard ensemble --set` (repeatable)",
    )  # fmt: skip
    args = parser.parse_args()
    overrides = list(args.set)
    members = args.members or (8 if args.quick else 24)
    few, many = (4, 16) if args.quick else MEMORY_MEMBERS
    result = {
        "machine": machine(),
        "scenario": str(SCENARIO.relative_to(ROOT)),
        "overrides": overrides,
    }
    print(f"machine: {result['machine']}", flush=True)
    result["compile"] = compile_times(overrides)
    print(f"compile: {result['compile']}", flush=True)
    result["scaling"] = scaling(members, overrides)
    result["scaling"]["members"] = members
    print(f"scaling: {result['scaling']}", flush=True)
    result["memory"] = peak_memory((few, many), overrides)
    print(f"memory: {result['memory']}", flush=True)
    result["machine"]["load_average_1min_at_end"] = os.getloadavg()[0]

    c, s, m = result["compile"], result["scaling"], result["memory"]
    rows = [
        (
            "machine",
            f"{result['machine']['cpu']}, {result['machine']['cores']} cores; load "
            f"{result['machine']['load_average_1min_at_start']:.1f} -> "
            f"{result['machine']['load_average_1min_at_end']:.1f}",
        ),
        (
            "first member, empty Numba cache (compile)",
            f"{c['empty_cache']['first_member_s']:.2f} s "
            f"(+{c['empty_cache']['first_extra_s']:.2f} s over a later member)",
        ),
        (
            "first member, filled cache (load)",
            f"{c['filled_cache']['first_member_s']:.2f} s "
            f"(+{c['filled_cache']['first_extra_s']:.2f} s)",
        ),
        (
            "later members",
            ", ".join(f"{t:.2f}" for t in c["filled_cache"]["later_members_s"]) + " s",
        ),
        ("import of the solver stack per process", f"{c['filled_cache']['import_solver_s']:.2f} s"),
        (
            f"{members} members, 1 process (warm)",
            f"{s['serial_wall_s']:.1f} s wall, {s['serial_compute_s']:.1f} s member compute",
        ),
        (f"{members} members, 2 warm workers", f"{s['two_warm_wall_s']:.1f} s wall"),
        (
            f"{members} members, 2 workers from cold",
            f"{s['two_cold_wall_s']:.1f} s wall "
            f"({s['two_cold_first_in_process']} first-in-process members)",
        ),
        ("parallel efficiency, 2 vs 1, warm", f"{100 * s['efficiency_warm']:.0f} %"),
        ("parallel efficiency, 2 vs 1, cold", f"{100 * s['efficiency_cold']:.0f} %"),
        ("member compute, 2 workers / 1 process", f"{s['member_slowdown_in_parallel']:.2f}"),
        ("overhead, serial (wall - compute) / compute", f"{100 * s['overhead_serial']:.1f} %"),
        ("driver work / compute, serial", f"{100 * s['driver_share_serial']:.2f} %"),
        (
            "overhead, 2 warm workers (2 wall - compute) / compute",
            f"{100 * s['overhead_two_warm']:.1f} %",
        ),
        ("identical maps, 1 and 2 workers", str(s["identical_maps_1_vs_2_workers"])),
    ]
    rows += [
        (f"peak RSS, {few} members", f"{m[few]['peak_rss_mib']:.0f} MiB"),
        (
            f"peak RSS, {many} members",
            f"{m[many]['peak_rss_mib']:.0f} MiB "
            f"({100 * (m[many]['peak_rss_mib'] / m[few]['peak_rss_mib'] - 1):+.1f} %)",
        ),
        ("aggregate (maps' accumulators)", f"{m[many]['aggregate_mib']:.1f} MiB"),
    ]
    print("\n| quantity | value |\n|---|---|")
    for k, v in rows:
        print(f"| {k} | {v} |")
    if args.json:
        args.json.write_text(json.dumps(result, indent=2, default=str))


if __name__ == "__main__":  # LocalCluster starts worker processes that re-import this file
    main()
