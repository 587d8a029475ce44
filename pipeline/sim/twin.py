"""The two-glider twin experiment the paper planned for its next sea trial.

For each model-error level the scenario's missions are flown once per aiming method from the same
start: aiming the glider's way (on board), with the ocean model, and with any other method of the
registry the simulator flies (:func:`flyable_methods`); each twin re-aims at every surfacing from
its own fix. The truth differs from the model as the scenario's ``[model_error] kind`` says, at
the level's RMS (measured, ``measured_error_mps``). The surfacing
error |true arrival - W| of every segment is summarised per level and method (median, mean and
90th percentile, in m and per km of segment length |W - L|) and drawn against the model error.
With ``n_seeds`` > 1 every level is flown once per seed (sensor, GPS and flight draws) and the
median gets a 95 % confidence interval over seeds; the navigation statistics of
:mod:`pipeline.sim.realism` of every twin stand beside those of real deployments.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import get_args

import numpy as np
import pandas as pd

from pipeline.config import UkfNoise
from pipeline.errors import ConfigError
from pipeline.io import atomic_path, write_table
from pipeline.log import get_logger
from pipeline.schema import TRUTH, TWIN
from pipeline.sim import fields, realism
from pipeline.sim.glider import fly_missions, runs_of
from pipeline.sim.scenario import Scenario
from pipeline.types import AimMethod

log = get_logger(__name__)



@dataclass(frozen=True)
class TwinResult:
    """``summary`` has the :data:`TWIN` columns; ``surfacings`` the :data:`TRUTH` rows of every
    twin glider and level; ``paths`` what was written."""

    scenario: str
    seed: int
    summary: pd.DataFrame
    surfacings: pd.DataFrame
    paths: list[Path]


def summarise(surfacings: pd.DataFrame, scenario: str, measured: dict[float, float] | None = None) -> pd.DataFrame:
    """The :data:`TWIN` summary of truth rows (segments only: surfacing_id > 0); ``measured``:
    the measured model error (m/s) per level."""
    from scipy import stats

    seg = surfacings[surfacings["surfacing_id"] > 0]
    rows = []
    for (err, aim), g in seg.groupby(["model_error_mps", "aim_method"], sort=True):
        e = g["surfacing_error_m"].to_numpy()
        per_km = e / (g["segment_length_m"].to_numpy() / 1000.0)
        medians = g.groupby("seed")["surfacing_error_m"].median().to_numpy()
        k = medians.size
        half = (stats.t.ppf(0.975, k - 1) * medians.std(ddof=1) / np.sqrt(k)) if k > 1 else np.nan
        rows.append({
            "scenario": scenario, "model_error_mps": float(err), "aim_method": aim, "n_segments": len(g),
            "n_seeds": k, "measured_error_mps": (measured or {}).get(float(err), float("nan")), "median_m": float(np.median(e)), "median_ci_low_m": float(medians.mean() - half),
            "median_ci_high_m": float(medians.mean() + half), "mean_m": float(np.mean(e)),
            "p90_m": float(np.percentile(e, 90)),
            "median_m_per_km": float(np.median(per_km)), "mean_m_per_km": float(np.mean(per_km)),
            "p90_m_per_km": float(np.percentile(per_km, 90)),
            "median_segment_km": float(np.median(g["segment_length_m"]) / 1000.0),
        })
    out = pd.DataFrame(rows, columns=TWIN.names)
    return out.astype({"n_segments": np.int32, "n_seeds": np.int32})


def _markdown(summary: pd.DataFrame) -> str:
    head = ("| model error (m/s) | measured (m/s) | aiming | segments | seeds | median (m) | median 95 % CI over seeds (m) | mean (m) | "
            "p90 (m) | median (m/km) | mean (m/km) | p90 (m/km) |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n")
    body = "".join(
        f"| {r.model_error_mps:.3f} | {r.measured_error_mps:.3f} | {r.aim_method} | {r.n_segments} | {r.n_seeds} | {r.median_m:.0f} | "
        f"{r.median_ci_low_m:.0f} - {r.median_ci_high_m:.0f} | {r.mean_m:.0f} | "
        f"{r.p90_m:.0f} | {r.median_m_per_km:.0f} | {r.mean_m_per_km:.0f} | {r.p90_m_per_km:.0f} |\n"
        for r in summary.itertuples())
    return head + body


def _figure(summary: pd.DataFrame, path: Path, title: str) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 7), layout="constrained")
    from pipeline import aiming

    for aim, g in summary.groupby("aim_method"):
        method = aiming.get(aim)
        color, label = method.color, method.label
        x = g["model_error_mps"].to_numpy()
        for ax, unit in zip(axes, ("m", "m_per_km")):
            ax.plot(x, g[f"median_{unit}"], "o-", color=color, label=f"{label}, median")
            if unit == "m" and g["n_seeds"].max() > 1:
                ax.fill_between(x, g["median_ci_low_m"], g["median_ci_high_m"], color=color, alpha=0.12,
                                label=f"{label}, 95 % CI over seeds")
            ax.plot(x, g[f"p90_{unit}"], "s--", color=color, alpha=0.6, label=f"{label}, 90th percentile")
    axes[0].set_ylabel("surfacing error |arrival - W| (m)")
    axes[0].set_yscale("log")
    axes[1].set_ylabel("surfacing error per km of segment (m/km)")
    for ax in axes:
        ax.set_xlabel("model error RMS per component (m/s)")
        ax.grid(alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=3, fontsize=7)
    fig.suptitle(title, fontsize=10)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110, metadata={"Software": None})
    plt.close(fig)
    return path


def flyable_methods(scenario: Scenario, methods: Sequence[str] | None = None) -> tuple[AimMethod, ...]:
    """``methods`` checked against what the simulator flies (:data:`pipeline.types.AimMethod`);
    None: every registered aiming method (:func:`pipeline.aiming.methods`) the scenario's
    gliders fly, in the registry's order (``glider`` and ``ocean`` only when one of them flies
    the kinematic truth). A method it cannot fly is refused, naming it."""
    from pipeline import aiming

    can = get_args(AimMethod)
    names = [m.name for m in aiming.methods()] if methods is None else list(methods)
    if methods is None:
        kinematic = any(g.settings.flight_model == "kinematic" for g in scenario.gliders)
        return tuple(m for m in names if m in (("glider", "ocean") if kinematic else can))
    bad = [m for m in names if m not in can]
    if bad or not names:
        registered = [m.name for m in aiming.methods()]
        raise ConfigError(f"twin: the simulator cannot fly aiming method(s) {bad or names!r}: it flies {list(can)} "
                          f"(registered: {registered}); choose among those it flies")
    return tuple(dict.fromkeys(names))


def twin(scenario: Scenario, model_errors_mps: Sequence[float], out_dir: Path, seed: int,
         *, noise: UkfNoise = UkfNoise(), n_seeds: int = 1, real: dict[str, pd.DataFrame] | None = None,
         methods: Sequence[AimMethod] | None = ("glider", "ocean")) -> TwinResult:
    """Run the twin experiment for each model-error level.

    Parameters
    ----------
    scenario : Scenario
        Missions, gliders and the model; its ``[model_error]`` scales set the error field's
        correlation, ``model_errors_mps`` its RMS (m/s per component).
    model_errors_mps : sequence of float
        Model-error levels (m/s, >= 0).
    out_dir : Path
        Writes ``out_dir/<scenario>/twin/{summary.csv, summary.md, surfacings.parquet, twin.png}``.
    seed : int
        Seed of the GPS and dead-reckoning draws (shared by the twins); seeds ``seed`` ..
        ``seed + n_seeds - 1`` are flown.
    noise : UkfNoise
        Dead-reckoning noise model (kinematic truth only).
    n_seeds : int
        Number of seeds (>= 1).
    methods : sequence of AimMethod, optional
        The aiming methods flown side by side (all but ``glider`` and ``ocean`` need the slocum
        truth); None: every registered method the scenario's gliders fly (:func:`flyable_methods`).
    real : dict of str to DataFrame, optional
        Ingested SEGMENTS of real deployments, by name: their navigation statistics are written
        beside the twins' (``summary.md``, ``realism.csv``).

    Returns
    -------
    TwinResult
    """
    levels = [float(e) for e in model_errors_mps]
    if not levels or any(not np.isfinite(e) or e < 0 for e in levels):
        raise ConfigError(f"twin: model errors must be finite and >= 0 m/s, got {list(model_errors_mps)!r}")
    if n_seeds < 1:
        raise ConfigError(f"twin: n_seeds must be >= 1, got {n_seeds!r}")
    methods = flyable_methods(scenario, methods)
    frames = []
    measured = {}
    for e in levels:
        sc = scenario.with_model_error(e)
        model = fields.model_field(sc)  # a smoothed truth's model depends on the level
        runs = [r for m in methods for r in runs_of(sc, m)]
        truth = fields.truth_field(sc, model)
        measured[e] = fields.measured_error_mps(sc, truth, model)
        for s in range(seed, seed + n_seeds):
            frames.append(fly_missions(runs, truth, model, s, noise, model_error_mps=e))
        log.info("twin %s: model error %.3f m/s flown (%d seeds)", scenario.name, e, n_seeds)
    surf = pd.concat(frames, ignore_index=True)
    summary = summarise(surf, scenario.name, measured)
    nav = [realism.segment_statistics(segs, name) for name, segs in (real or {}).items()]
    nav += [realism.truth_statistics(g, f"twin {aim}, model error {e:.3f} m/s")
            for (e, aim), g in surf.groupby(["model_error_mps", "aim_method"], sort=True)]
    d = Path(out_dir) / scenario.name / "twin"
    with atomic_path(d / "summary.csv") as tmp:
        summary.to_csv(tmp, index=False, float_format="%.6g")
    with atomic_path(d / "realism.csv") as tmp:
        pd.DataFrame(nav).to_csv(tmp, index=False, float_format="%.6g")
    with atomic_path(d / "summary.md") as tmp:
        seeds = f"seed {seed}" if n_seeds == 1 else f"seeds {seed}-{seed + n_seeds - 1}"
        tmp.write_text(f"# Twin experiment: scenario {scenario.name}, {seeds} (synthetic)\n\n" + _markdown(summary)
                       + "\n## Navigation statistics beside real deployments\n\n" + realism.markdown(nav))
    paths = [d / "summary.csv", d / "realism.csv", d / "summary.md",
             write_table(surf.assign(synthetic=True), d / "surfacings.parquet", TRUTH.schema),
             _figure(summary, d / "twin.png", f"Twin experiment, scenario {scenario.name} (synthetic, seed {seed})")]
    return TwinResult(scenario.name, seed, summary, surf, paths)
