"""Figures of the report (matplotlib, Agg backend): a map per mission (with the GSHHS coastline
of :mod:`pipeline.reports.coast` and every registered aiming method's aim points, in its
registered colour), histograms of the Tables 1-3 differences, and the surfacing error against the
segment length. Every title says "(synthetic)" when the ocean input was."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from pipeline import aiming, geo  # noqa: E402
from pipeline.aiming.points import aim_points  # noqa: E402
from pipeline.export.frames import ellipse_polygon  # noqa: E402
from pipeline.io import read_table, sha256_file  # noqa: E402
from pipeline.layout import figure_file  # noqa: E402
from pipeline.reports import coast  # noqa: E402
from pipeline.reports.firmware import dr_error_figure  # noqa: E402
from pipeline.reports.png import content_key, keyed, up_to_date  # noqa: E402
from pipeline.reports.tables import SURFACING, TABLES, differences, exclusions  # noqa: E402

DPI = 110
#: map markers of the aim points: the paper's two keep theirs, the other methods take the rest in turn
AIM_MARKERS = {"glider": "^", "ocean": "v"}
OTHER_MARKERS = ("o", "s", "D", "P", "X", "<", ">", "h")
#: the UKF ellipses' colour (one no registered method uses)
ELLIPSE_COLOR = "tab:pink"


def _box(rows: pd.DataFrame, tracks: pd.DataFrame | None, layers: list[tuple] = ()) -> tuple[float, float, float, float]:
    """(west, south, east, north) of everything a mission map draws (its rows' positions, the
    tracks, the (lon, lat, ...) ``layers``), with a 10 % margin."""
    lons = [rows[c].to_numpy(float) for c in rows.columns if c.endswith("_lon_deg")]
    lats = [rows[c].to_numpy(float) for c in rows.columns if c.endswith("_lat_deg")]
    lons += [np.asarray(layer[0], float) for layer in layers]
    lats += [np.asarray(layer[1], float) for layer in layers]
    if tracks is not None and len(tracks):
        lons.append(tracks["lon_deg"].to_numpy(float))
        lats.append(tracks["lat_deg"].to_numpy(float))
    lon, lat = np.concatenate(lons), np.concatenate(lats)
    ok = np.isfinite(lon) & np.isfinite(lat)
    if not ok.any():
        return -1.0, -1.0, 1.0, 1.0
    w, e, s, n = lon[ok].min(), lon[ok].max(), lat[ok].min(), lat[ok].max()
    reach = rows["ukf_semi_major_m"].to_numpy(float) if "ukf_semi_major_m" in rows else np.array([])
    reach_deg = float(np.nanmax(reach)) / 111_320.0 if np.isfinite(reach).any() else 0.0
    pad_lat = max(0.1 * (n - s), 0.002, reach_deg)
    pad_lon = max(0.1 * (e - w), pad_lat / max(np.cos(np.deg2rad(0.5 * (s + n))), 0.05))
    return float(w - pad_lon), float(s - pad_lat), float(e + pad_lon), float(n + pad_lat)


def _nice(length_m: float) -> float:
    """The largest 1, 2 or 5 x 10^k metres not above ``length_m``."""
    k = 10.0 ** np.floor(np.log10(length_m))
    return float(max(m * k for m in (1.0, 2.0, 5.0) if m * k <= length_m))


def _scale_bar(ax, box: tuple[float, float, float, float]) -> None:
    """A scale bar of a round length, about a quarter of the map's width, at its lower left."""
    w, s, e, n = box
    lat = s + 0.06 * (n - s)
    width_m = float(geo.inverse(lat, w, lat, e)[0])
    length_m = _nice(0.25 * width_m)
    x0 = w + 0.05 * (e - w)
    x1 = float(geo.forward(lat, x0, 90.0, length_m)[1])
    ax.plot([x0, x1], [lat, lat], color="k", lw=3, solid_capstyle="butt", zorder=6)
    text = f"{length_m / 1000:g} km" if length_m >= 1000 else f"{length_m:g} m"
    ax.annotate(text, (0.5 * (x0 + x1), lat), xytext=(0, 4), textcoords="offset points", ha="center", fontsize=8,
                zorder=6)


#: a map whose nearest land is closer than this is widened to show that coast
COAST_CONTEXT_M = 25_000.0
#: the coast is drawn cut to the map's box widened by this fraction of its size on each side
#: (what lies beyond is off the map: the same map, without drawing the far coast)
COAST_MARGIN = 1.0


def _with_coast(box: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
    """``box`` widened to the nearest coastline when that is within :data:`COAST_CONTEXT_M`."""
    w, s, e, n = box
    if any(p.land for p in coast.polygons(w, s, e, n)):
        return box
    near = coast.nearest_land(0.5 * (w + e), 0.5 * (s + n))
    if near is None or near.distance_m > COAST_CONTEXT_M:
        return box
    pad = 0.25 * max(n - s, 0.01)
    return (min(w, near.lon_deg - pad), min(s, near.lat_deg - pad), max(e, near.lon_deg + pad),
            max(n, near.lat_deg + pad))


def _coastline(ax, box: tuple[float, float, float, float]) -> str:
    """Draw the GSHHS land inside ``box``; returns '' or why there is no coastline on the map."""
    w, s, e, n = box
    shapes = coast.polygons(w, s, e, n)
    dx, dy = COAST_MARGIN * (e - w), COAST_MARGIN * (n - s)
    for p in shapes:  # lakes after land, in the sea's colour
        p = coast.clipped(p, w - dx, s - dy, e + dx, n + dy)
        ax.fill(p.lon_deg, p.lat_deg, facecolor="#e8dcc0" if p.land else "white", edgecolor="0.45", lw=0.7,
                zorder=0.5 if p.land else 0.6)
    if any(p.land for p in shapes):
        ax.fill([], [], facecolor="#e8dcc0", edgecolor="0.45", label=f"land: {coast.SOURCE}")
        return ""
    near = coast.nearest_land(0.5 * (w + e), 0.5 * (s + n))
    where = (f"nearest land {near.distance_m / 1000:.0f} km at {near.bearing_deg:.0f} deg" if near
             else "no land within 3 deg")
    return f"open sea: no coastline in this box ({where}, {coast.SOURCE})"


def _aim_layers(rows: pd.DataFrame, aims: pd.DataFrame | None) -> list[tuple]:
    """(lon, lat, marker, colour, label, size) of each registered method's aim points (one layer
    per method, labelled ``A_<method>``), then the replay's predicted surfacings and W."""
    layers, others = [], iter(OTHER_MARKERS * 8)
    for method, lat, lon in aim_points(rows, aims):
        marker = AIM_MARKERS.get(method.name) or next(others)
        layers.append((lon, lat, marker, method.color, f"A_{method.name}", 30))
    for name, marker in (("glider", "x"), ("ocean", "+")):
        layers.append((rows[f"pred_{name}_lon_deg"], rows[f"pred_{name}_lat_deg"], marker, aiming.get(name).color,
                       f"predicted surfacing (A_{name})", 30))
    return layers + [(rows["wpt_lon_deg"], rows["wpt_lat_deg"], "*", "tab:red", "waypoint W", 90)]


def mission_map(rows: pd.DataFrame, tracks: pd.DataFrame | None, aims: pd.DataFrame | None = None):
    """Map of one mission: GSHHS coastline, fixes, waypoints, the aim points of every registered
    method (the replay's ``glider`` and ``ocean``, the others from their ``aims`` rows, AIMS),
    predicted surfacings with the UKF 3-sigma ellipses, replayed tracks and a scale bar.

    Longitude is scaled by cos(latitude) so that distances are true in both directions (at the
    map's median latitude: a local equidistant map).
    """
    fig, ax = plt.subplots(figsize=(11, 7))
    # fixed margins that leave the legend room at the right: a constrained layout measured every
    # text twice (0.4 s of a map's 1.4 s) and still cut the legend's longest entry
    fig.subplots_adjust(left=0.08, right=0.68, bottom=0.08, top=0.9)
    layers = _aim_layers(rows, aims)
    box = _with_coast(_box(rows, tracks, layers))
    if tracks is not None and len(tracks):
        # one line per segment, in segment order, each in its rows' order (a groupby cost 0.2 s a map)
        seg = tracks["segment_id"].to_numpy()
        order = np.argsort(seg, kind="stable")
        xy = tracks[["lon_deg", "lat_deg"]].to_numpy(float)[order]
        lines = np.split(xy, np.flatnonzero(np.diff(seg[order])) + 1)
        ax.add_collection(LineCollection(lines, colors="0.7", linewidths=0.6, zorder=1,
                                         label="replayed flight towards A_ocean"))
    fixes = pd.concat([rows[["start_time_utc", "start_lon_deg", "start_lat_deg"]].set_axis(["t", "lon", "lat"], axis=1),
                       rows[["end_time_utc", "end_lon_deg", "end_lat_deg"]].set_axis(["t", "lon", "lat"], axis=1)])
    fixes = fixes.dropna().sort_values("t")
    ax.plot(fixes["lon"], fixes["lat"], ".-", color="k", lw=0.8, ms=3, label="GPS fixes (L, surfacing)", zorder=2)
    has_ellipse = np.isfinite(rows[["pred_ocean_lat_deg", "pred_ocean_lon_deg", "ukf_semi_major_m",
                                    "ukf_semi_minor_m", "ukf_orientation_deg"]].to_numpy(float)).all(axis=1)
    if has_ellipse.any():
        r = rows[has_ellipse]
        elat, elon = ellipse_polygon(r["pred_ocean_lat_deg"], r["pred_ocean_lon_deg"], r["ukf_semi_major_m"],
                                     r["ukf_semi_minor_m"], r["ukf_orientation_deg"])
        ax.add_collection(LineCollection([np.column_stack([elon[i], elat[i]]) for i in range(len(elat))],
                                         colors=ELLIPSE_COLOR, linewidths=0.7, alpha=0.8, zorder=2.5,
                                         label="UKF 3-sigma ellipse at the predicted surfacing (A_ocean)"))
    for lon, lat, marker, color, label, size in layers:
        ax.scatter(lon, lat, marker=marker, color=color, s=size, label=label, zorder=3, alpha=0.8)
    why = _coastline(ax, box)
    ax.set_xlim(box[0], box[2])
    ax.set_ylim(box[1], box[3])
    ax.set_aspect(1.0 / max(np.cos(np.deg2rad(0.5 * (box[1] + box[3]))), 0.05))
    _scale_bar(ax, box)
    ax.ticklabel_format(useOffset=False)
    ax.set_xlabel("longitude (deg)")
    ax.set_ylabel("latitude (deg)")
    source = rows["ocean_source"].iloc[0] if len(rows) else ""
    ax.set_title(f"{rows['mission'].iloc[0] if len(rows) else ''}: ocean {source}{synthetic_label(rows)}"
                 + (f"\n{why}" if why else ""), fontsize=9)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    ax.grid(alpha=0.3)
    return fig


def synthetic_label(replay_df: pd.DataFrame) -> str:
    """' (synthetic)' when any row's ocean input is synthetic, else ''."""
    return " (synthetic)" if len(replay_df) and replay_df["ocean_synthetic"].astype(bool).any() else ""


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
    fig.suptitle(f"Tables 1-3, ocean {', '.join(sorted(set(replay_df['ocean_source'])))}{synthetic_label(replay_df)}\n"
                 + "; ".join(f"{k}: {v[2].split(': ')[1]}" for k, v in TABLES.items()), fontsize=8)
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
    ax.set_title(f"Actual surfacing error, ocean {', '.join(sorted(set(replay_df['ocean_source'])))}"
                 f"{synthetic_label(replay_df)}", fontsize=9)
    ax.grid(alpha=0.3)
    if len(df) and df["mission"].nunique() <= 12:
        ax.legend(fontsize=7)
    return fig


def draw_keyed(path: Path, key: str, draw: Callable[..., Any], args: tuple) -> Path:
    """:func:`pipeline.reports.png.keyed` of figure ``draw(*args)`` (one job of :func:`figures`)."""
    return keyed(path, key, lambda: draw(*args), DPI)


def _mission_map_of(rows: pd.DataFrame, track: Path | None, aims: pd.DataFrame | None):
    """:func:`mission_map` with the mission's TRACKS read from ``track`` (a figure job: the worker
    drawing it reads the file, not the driver)."""
    return mission_map(rows, read_table(track) if track is not None else None, aims)


def figures(replay_df: pd.DataFrame, tracks: dict[str, Path], out_dir: Path,
            aims: pd.DataFrame | None = None, fan_out: Callable[[Callable, list[tuple]], list] | None = None
            ) -> list[Path]:
    """Write ``map_<mission>.png`` (with the aim points of every registered method that has
    ``aims`` rows, AIMS), ``histograms.png``, ``surfacing_error.png`` and ``dr_error.png`` into
    ``out_dir``; returns their paths.

    Parameters
    ----------
    replay_df, aims : pandas.DataFrame
        The deployment's REPLAY rows, AIMS rows (or None).
    tracks : dict of str to Path
        The TRACKS file (``tracks/<mission>.parquet``) of each mission that has one; a map's key
        holds the file's SHA-256.
    out_dir : Path
        The figures folder.
    fan_out : callable, optional
        ``fan_out(draw_keyed, jobs)`` draws the figures not up to date (the run hands its
        workers', :attr:`pipeline.run.registry.StageContext.fan_out`); default: here, in turn.
    """
    out_dir = Path(out_dir)
    jobs = []
    for mission, rows in replay_df.groupby("mission", sort=True):  # an unchanged mission keeps its map
        track = tracks.get(str(mission))
        own = aims[aims["mission"] == mission] if aims is not None else None
        path = figure_file(out_dir, f"map_{mission}")
        key = content_key(path.name, rows, sha256_file(track) if track is not None else "no track",
                          own if own is not None else "no aims", [(m.name, m.color) for m in aiming.methods()])
        jobs.append((path, key, _mission_map_of, (rows, track, own)))
    key = content_key("deployment", replay_df)
    jobs += [(figure_file(out_dir, name), key, draw, (replay_df,))
             for name, draw in (("histograms", histograms), ("surfacing_error", surfacing_error),
                                ("dr_error", dr_error_figure))]
    stale = [job for job in jobs if not up_to_date(job[0], job[1])]
    if fan_out is None:
        for job in stale:
            draw_keyed(*job)
    else:
        fan_out(draw_keyed, stale)
    return [job[0] for job in jobs]
