"""The settings the accuracy sweep runs: one row a set of ``[numerics]`` values."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Row:
    """One setting of the sweep: ``[numerics]`` keys, the others from the ``accuracy`` preset.

    Parameters
    ----------
    name : str
        Short label (plot and CSV).
    group : str
        What the row varies: ``"spacing"``, ``"smoothing"``, ``"time step"``, ...
    numerics : dict
        ``[numerics]`` keys of the row (``particle_spacing`` included).
    pareto : bool
        Whether the row competes for the Pareto front (repeats of the baseline do not).
    """

    name: str
    group: str
    numerics: dict = field(default_factory=dict)
    pareto: bool = True


#: Particle spacings of the full sweep's resolution study (m): a factor 8, sqrt(2) apart.
SPACINGS = (1.0, 1.41, 2.0, 2.83, 4.0, 5.66, 8.0)


#: Spacing (m) at which the full sweep varies the other choices.
BASE_SPACING = 2.0


#: Spacing (m) at which the quick sweep varies the other choices.
QUICK_BASE_SPACING = 4.0


def _variations(s: float) -> list[Row]:
    """One choice at a time around the balanced preset, at spacing ``s``."""

    def row(name, group, **numerics):
        return Row(name, group, {"particle_spacing": s, **numerics})

    return [
        row("eta=1.5", "smoothing", smoothing_factor=1.5),
        row("eta=1.75", "smoothing", smoothing_factor=1.75),
        row("eta=2.5", "smoothing", smoothing_factor=2.5),
        row("eta=3", "smoothing", smoothing_factor=3.0),
        row("fixed l", "smoothing", variable_smoothing=False),
        row("l ratio 2", "smoothing", max_smoothing_ratio=2.0),
        row("l ratio 8", "smoothing", max_smoothing_ratio=8.0),
        row("cfl=0.1", "time step", cfl=0.1),
        row("cfl=1", "time step", cfl=1.0),
        row("c_diff=0.05", "time step", c_diff=0.05),
        row("c_diff=0.2", "time step", c_diff=0.2),
        row("c_diff=0.4", "time step", c_diff=0.4),
        row("c_diff=0.8", "time step", c_diff=0.8),
        row("heun", "integrator", integrator="heun"),
        row("heun c_diff=0.2", "integrator", integrator="heun", c_diff=0.2),
        row("heun c_diff=0.4", "integrator", integrator="heun", c_diff=0.4),
        row("heun c_diff=0.8", "integrator", integrator="heun", c_diff=0.8),
        row("forward dH", "terrain gradient", terrain_gradient="forward"),
        row("sobel dH", "terrain gradient", terrain_gradient="sobel"),
        row("visc 0.1", "viscosity smoothing", viscosity_smoothing=0.1),
        row("visc 0.3", "viscosity smoothing", viscosity_smoothing=0.3),
        row("visc 1", "viscosity smoothing", viscosity_smoothing=1.0),
        row("no separation", "separation push", min_separation=0.0),
        row("separation 0.25", "separation push", min_separation=0.25),
        row("no grad corr", "gradient", gradient_correction=False),
        row("not well-bal.", "gradient", well_balanced=False),
        row("spiky gradient", "gradient", gradient_form="spiky"),
        row("eta=2.5 c_diff=0.4", "combination", smoothing_factor=2.5, c_diff=0.4),
        row("eta=2.5 heun", "combination", smoothing_factor=2.5, integrator="heun"),
        row("eta=2.5 heun c_diff=0.2", "combination", smoothing_factor=2.5, integrator="heun",
            c_diff=0.2),
        row("eta=2.5 heun c_diff=0.4", "combination", smoothing_factor=2.5, integrator="heun",
            c_diff=0.4),
    ]  # fmt: skip


def _implicit_rows(s: float) -> list[Row]:
    """The implicit integrator around its defaults, at spacing ``s``."""
    implicit = {"particle_spacing": s, "integrator": "implicit"}
    return [
        Row("implicit", "integrator", implicit),
        Row("implicit tol=0.3", "integrator", {**implicit, "implicit_tolerance": 0.3}),
        Row("implicit picard", "integrator", {**implicit, "implicit_step": "picard"}),
    ]


def default_rows(quick: bool = False) -> list[Row]:
    """List the rows of the full (or quick) sweep.

    Parameters
    ----------
    quick : bool
        Fewer rows, coarser: the resolution study on 2 to 8 m and the variations at 4 m.

    Returns
    -------
    list of Row
        The baseline first, then the resolution study, the variations (the implicit
        integrator's rows included), the combinations,
        the presets, and two repeats of the baseline (to see the machine's noise).
    """
    base = QUICK_BASE_SPACING if quick else BASE_SPACING
    spacings = (2.0, 2.83, 4.0, 5.66, 8.0) if quick else SPACINGS
    rows = [Row("balanced", "baseline", {"particle_spacing": base})]
    rows += [Row(f"s={s:g}", "spacing", {"particle_spacing": s}) for s in spacings if s != base]
    rows += _variations(base)
    rows += _implicit_rows(base)
    if not quick:
        heun = [s for s in SPACINGS if s >= 2.0]
        rows += [
            Row(
                f"heun s={s:g}",
                "spacing x integrator",
                {"particle_spacing": s, "integrator": "heun"},
            )  # fmt: skip
            for s in heun
            if s != base
        ]
        rows += [
            Row(f"eta=2.5 s={s:g}", "spacing x smoothing",
                {"particle_spacing": s, "smoothing_factor": 2.5})
            for s in SPACINGS
            if s >= 1.41 and s != base
        ]  # fmt: skip
    rows += [
        Row(f"preset {p}", "preset", {"particle_spacing": base, "accuracy": p})
        for p in ("fast", "balanced", "accurate")
    ]
    if not quick:  # the presets across the resolution study ("balanced" is its rows)
        rows += [
            Row(f"{p} s={s:g}", "preset x spacing", {"particle_spacing": s, "accuracy": p})
            for s in (1.41, 2.83, 4.0, 8.0)
            for p in ("fast", "accurate")
        ]
    rows += [
        Row(f"balanced (repeat {k})", "baseline repeat", {"particle_spacing": base}, pareto=False)
        for k in (1, 2)
    ]
    return rows
