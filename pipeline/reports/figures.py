"""Figures of the report (matplotlib, Agg backend): a map per mission, histograms of the
Tables 1-3 differences, and the surfacing error against the segment length."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from pipeline.reports.firmware import dr_error_figure  # noqa: E402
from pipeline.reports.png import content_key, save_png, up_to_date  # noqa: E402
from pipeline.reports.tables import SURFACING, TABLES, differences, exclusions  # noqa: E402

DPI = 110


def _keyed(path: Path, key: str, draw) -> Path:
    """Draw and save ``path`` unless it already holds the figure of ``key``."""
    if not up_to_date(path, key):
        save_png(draw(), path, key, DPI)
    return path


def mission_map(rows: pd.DataFrame, tracks: pd.DataFrame | None):
    """Map of one mission: fixes, waypoints, both aim points, predicted surfacings, replayed tracks.

    Longitude is scaled by cos(latitude) so that distances are true in both directions.
    """
    fig, ax = plt.subplots(figsize=(8, 7))
    if tracks is not None and len(tracks):
        for _, tr in tracks.groupby("segment_id"):
            ax.plot(tr["lon_deg"], tr["lat_deg"], color="0.75", lw=0.6, zorder=1)
    fixes = pd.concat([rows[["start_time_utc", "start_lon_deg", "start_lat_deg"]].set_axis(["t", "lon", "lat"], axis=1),
                       rows[["end_time_utc", "end_lon_deg", "end_lat_deg"]].set_axis(["t", "lon", "lat"], axis=1)])
    fixes = fixes.dropna().sort_values("t")
    ax.plot(fixes["lon"], fixes["lat"], "-", color="k", lw=0.8, label="GPS fixes (L, surfacing)", zorder=2)
    ax.plot(fixes["lon"], fixes["lat"], ".", color="k", ms=3, zorder=2)
    layers = (("aim_glider_lon_deg", "aim_glider_lat_deg", "^", "tab:blue", "A_glider", 30),
              ("aim_ocean_lon_deg", "aim_ocean_lat_deg", "v", "tab:green", "A_ocean", 30),
              ("pred_glider_lon_deg", "pred_glider_lat_deg", "x", "tab:blue", "predicted surfacing (A_glider)", 30),
              ("pred_ocean_lon_deg", "pred_ocean_lat_deg", "+", "tab:green", "predicted surfacing (A_ocean)", 30),
              ("wpt_lon_deg", "wpt_lat_deg", "*", "tab:red", "waypoint W", 90))
    for lon, lat, marker, color, label, size in layers:
        ax.scatter(rows[lon], rows[lat], marker=marker, color=color, s=size, label=label, zorder=3, alpha=0.8)
    lats = rows["start_lat_deg"].to_numpy(float)
    mid = float(np.median(lats[np.isfinite(lats)])) if np.isfinite(lats).any() else 0.0
    ax.set_aspect(1.0 / max(np.cos(np.deg2rad(mid)), 0.05), adjustable="datalim")
    ax.ticklabel_format(useOffset=False)
    ax.set_xlabel("longitude (deg)")
    ax.set_ylabel("latitude (deg)")
    source = rows["ocean_source"].iloc[0] if len(rows) else ""
    synthetic = " (synthetic)" if len(rows) and bool(rows["ocean_synthetic"].iloc[0]) else ""
    ax.set_title(f"{rows['mission'].iloc[0] if len(rows) else ''}: ocean {source}{synthetic}", fontsize=10)
    ax.legend(fontsize=7, loc="best")
    ax.grid(alpha=0.3)
    return fig


def histograms(replay_df: pd.DataFrame):
    """Histograms of the range and bearing differences of Tables 1-3 (included rows only)."""
    fig, axes = plt.subplots(2, 3, figsize=(12, 6.5))
    for j, (table, (x, y, title)) in enumerate(TABLES.items()):
        rng, brg = differences(replay_df, table)
        keep = (exclusions(replay_df, (x, y)).to_numpy(object) == "") & np.isfinite(rng) & np.isfinite(brg)
        for i, (vals, unit) in enumerate(((rng[keep], "range difference (m)"), (brg[keep], "bearing difference (deg)"))):
            ax = axes[i, j]
            if vals.size:
                ax.hist(vals, bins=min(40, max(5, vals.size // 3)), color="tab:gray")
            ax.set_xlabel(unit)
            ax.tick_params(axis="x", labelrotation=30)
            ax.set_title(f"{title.split(':')[0]} (n={vals.size})" if i == 0 else "", fontsize=9)
    axes[0, 0].set_ylabel("segments")
    axes[1, 0].set_ylabel("segments")
    fig.suptitle("; ".join(f"{k}: {v[2].split(': ')[1]}" for k, v in TABLES.items()), fontsize=8)
    fig.tight_layout()
    return fig


def surfacing_error(replay_df: pd.DataFrame):
    """Actual surfacing error |fix - W| against the segment length |W - L|, per mission."""
    keep = exclusions(replay_df, (SURFACING,)).to_numpy(object) == ""
    df = replay_df[keep]
    fig, ax = plt.subplots(figsize=(7, 5))
    for mission, m in df.groupby("mission", sort=True):
        ax.scatter(m["range_wpt_m"] / 1000.0, m["actual_error_m"], s=12, label=str(mission))
    ax.set_xlabel("segment length |W - L| (km)")
    ax.set_ylabel("surfacing error |fix - W| (m)")
    ax.grid(alpha=0.3)
    if len(df) and df["mission"].nunique() <= 12:
        ax.legend(fontsize=7)
    return fig


def figures(replay_df: pd.DataFrame, tracks: dict[str, pd.DataFrame], out_dir: Path) -> list[Path]:
    """Write ``map_<mission>.png``, ``histograms.png``, ``surfacing_error.png`` and ``dr_error.png``
    into ``out_dir``."""
    out_dir = Path(out_dir)
    paths = []
    for mission, rows in replay_df.groupby("mission", sort=True):  # an unchanged mission keeps its map
        track = tracks.get(str(mission))
        path = out_dir / f"map_{mission}.png"
        key = content_key(path.name, rows, track if track is not None else "no track")
        paths.append(_keyed(path, key, lambda: mission_map(rows, track)))
    key = content_key("deployment", replay_df)
    paths.append(_keyed(out_dir / "histograms.png", key, lambda: histograms(replay_df)))
    paths.append(_keyed(out_dir / "surfacing_error.png", key, lambda: surfacing_error(replay_df)))
    paths.append(_keyed(out_dir / "dr_error.png", key, lambda: dr_error_figure(replay_df)))
    return paths
