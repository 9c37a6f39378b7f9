"""Footprints saved by ``bench_ten_days.py --footprints`` compared as seed ensembles.

    python benchmarks/footprint_frequencies.py fp.npz [more.npz ...] [--groups SPEC:SEEDS ...]

A footprint that turns on the seed of the vents' particle placement (the ten-day scene's day-10
footprint: two seeds of one setting share 74-84 %) cannot be judged one run against one run:
two settings are compared by the inundation frequencies of their seeds (the share of a group's
runs whose footprint holds a node). Each group is an integrator spec of the files (the
``integrator`` part of their ``integrator|days|seed`` keys) and a set of its seeds, e.g.
``implicit:1,2,3`` ``implicit:4,5,6`` ``implicit@5:1,2,3`` (default: each spec with all its
seeds). For every two groups it prints:

- the frequency maps' similarity ``sum min(p1, p2) / sum max(p1, p2)`` (the Jaccard index of
  two fuzzy sets, Ruzicka's similarity; 1 for the same maps);
- the Jaccard index of their majority footprints (the nodes more than half of a group's runs
  reach), and of the nodes every run of each reaches;
- the Jaccard indices of every run of one against every run of the other;

and within each group the Jaccard indices of every two of its runs: the spread a difference
between groups is judged against. Two disjoint seed sets of one setting give the figures'
floor.
"""

import argparse
import itertools

import numpy as np


def _jaccard(a, b):
    union = np.count_nonzero(a | b)
    return float(np.count_nonzero(a & b) / union) if union else 1.0


def _load(paths):
    """``{spec: {seed: footprint}}`` of the files' ``integrator|days|seed`` keys."""
    runs = {}
    for path in paths:
        with np.load(path) as f:
            for key in f.files:
                spec, days, seed = key.split("|")
                runs.setdefault(f"{spec}|{days}", {})[seed] = f[key]
    return runs


def _groups(runs, wanted):
    """The groups ``(name, [footprints])`` asked for (``SPEC:SEEDS``), or one per spec."""
    if not wanted:
        return [(spec, list(by_seed.values())) for spec, by_seed in runs.items()]
    out = []
    for item in wanted:
        spec, _, seeds = item.partition(":")
        matches = [k for k in runs if k.split("|")[0] == spec]
        if len(matches) != 1:
            raise SystemExit(f"--groups {item}: spec {spec!r} matches {matches or 'no runs'}")
        by_seed = runs[matches[0]]
        keys = seeds.split(",") if seeds else list(by_seed)
        missing = [s for s in keys if s not in by_seed]
        if missing:
            raise SystemExit(f"--groups {item}: no run of seed {', '.join(missing)}")
        out.append((f"{matches[0]} seeds {','.join(keys)}", [by_seed[s] for s in keys]))
    return out


def compare(groups):
    """Rows of figures (dicts) for every group and every two groups."""
    rows = []
    for name, fps in groups:
        j = [_jaccard(a, b) for a, b in itertools.combinations(fps, 2)]
        rows.append(dict(groups=name, runs=len(fps), within=j))
    for (n1, f1), (n2, f2) in itertools.combinations(groups, 2):
        p1, p2 = np.mean(f1, axis=0), np.mean(f2, axis=0)
        rows.append(dict(
            groups=f"{n1} | {n2}",
            frequency_similarity=float(np.minimum(p1, p2).sum() / max(np.maximum(p1, p2).sum(), 1e-300)),
            majority_jaccard=_jaccard(p1 > 0.5, p2 > 0.5),
            all_runs_jaccard=_jaccard(p1 >= 1.0, p2 >= 1.0),
            across=[_jaccard(a, b) for a in f1 for b in f2],
        ))  # fmt: skip
    return rows


def _span(values):
    return f"{min(values):.3f}-{max(values):.3f} (mean {np.mean(values):.3f})" if values else "-"


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("files", nargs="+", help="footprints saved by bench_ten_days.py --footprints")
    p.add_argument("--groups", nargs="*", default=None, help="SPEC:SEED,SEED,... each")
    a = p.parse_args(argv)
    for row in compare(_groups(_load(a.files), a.groups)):
        if "within" in row:
            print(f"{row['groups']}: {row['runs']} runs, Jaccard of two {_span(row['within'])}")
        else:
            print(
                f"{row['groups']}: frequencies sum min / sum max {row['frequency_similarity']:.3f}, "
                f"majority footprints' Jaccard {row['majority_jaccard']:.3f}, every run's "
                f"{row['all_runs_jaccard']:.3f}; run against run {_span(row['across'])}"
            )


if __name__ == "__main__":
    main()
