"""The report as self-contained HTML: ``reports/index.html`` (the deployment at a glance, Tables
1-3 with their captions, the figures) and ``reports/missions/<mission>.html`` (its map, its
sortable segments table, links to its ``.rrd`` / ``.mcap`` and the commands that open them).

Nothing is fetched from the network: the style and the table-sorting script are inline, the
figures are the PNGs of ``reports/figures/`` beside the pages, every link is relative.
"""

from __future__ import annotations

import html
import os
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.export.formats import formats, get
from pipeline.io import atomic_path, read_table
from pipeline.layout import REPORT_TABLE_FORMATS, DeploymentLayout
from pipeline.reports.figures import synthetic_label
from pipeline.reports.tables import HEADING, STATISTICS, SURFACING, difference_tables, scope_values
from pipeline.schema import REJECTS, SEGMENTS, SURFACINGS

#: figure stem -> caption, for the deployment figures (maps are captioned per mission)
CAPTIONS = {
    "histograms": "Distribution of the range and bearing differences of Tables 1-3 over the included segments.",
    "surfacing_error": "Actual surfacing error |first fix after surfacing - W| against the segment length |W - L|, "
                       "per mission.",
    "ukf_fig2_attitude_only": "Paper Fig. 2: the dead-reckoning UKF's 3-sigma ellipses along a 2 km segment "
                              "with the attitude sensor only.",
    "ukf_fig3_attitude_pressure": "Paper Fig. 3: the same with the attitude and pressure sensors.",
}
#: table -> caption in words (the statistics are of the signed differences X - Y)
TABLE_CAPTIONS = {
    "table1": "Table 1. Where the ocean model would have aimed against where the glider aimed: range and "
              "bearing from the dive start L to A_ocean minus those from L to A_glider.",
    "table2": "Table 2. Where the glider aimed against where it was going: range and bearing from L to "
              "A_glider minus those from L to the waypoint W.",
    "table3": "Table 3. Where the ocean model would have aimed against the waypoint: range and bearing from "
              "L to A_ocean minus those from L to W.",
    SURFACING: "Surfacing error: distance from the first GPS fix after the dive to the waypoint W, in metres "
               "and per kilometre of segment length.",
    HEADING: "Heading offset: the replayed on-board bearing minus the glider's measured heading on the dive.",
}
STYLE = """
body{font-family:system-ui,sans-serif;margin:1.5em auto;max-width:75em;padding:0 1em;color:#222}
h1{font-size:1.5em}h2{font-size:1.2em;margin-top:1.6em;border-bottom:1px solid #ccc}
table{border-collapse:collapse;margin:.6em 0;font-size:.85em}
th,td{border:1px solid #ccc;padding:.2em .5em;text-align:right}th{background:#f2f2f2}
td:first-child,th:first-child{text-align:left}caption{caption-side:top;text-align:left;padding:.3em 0;
font-style:italic;max-width:60em}table.sortable th{cursor:pointer}table.sortable th:after{content:" \\2195";
color:#999}figure{margin:1em 0}figure img{max-width:100%;border:1px solid #ddd}figcaption{font-size:.9em}
code{background:#f4f4f4;padding:0 .2em}.warn{color:#a40}nav a{margin-right:1em}
"""
#: click a header to sort by that column (numbers numerically), click again to reverse
SORT_JS = """
document.querySelectorAll('table.sortable').forEach(function(t){
  t.querySelectorAll('th').forEach(function(th,i){th.addEventListener('click',function(){
    var b=t.tBodies[0],rows=Array.from(b.rows),up=th.dataset.dir!=='up';th.dataset.dir=up?'up':'down';
    rows.sort(function(r,s){var x=r.cells[i].dataset.v||r.cells[i].textContent,
      y=s.cells[i].dataset.v||s.cells[i].textContent,a=parseFloat(x),c=parseFloat(y);
      var d=(isNaN(a)||isNaN(c))?x.localeCompare(y):a-c;return up?d:-d;});
    rows.forEach(function(r){b.appendChild(r);});});});});
"""
#: mission page: (column, header, digits or None for text)
SEGMENT_COLUMNS = (
    ("segment_id", "segment", 0), ("start_time_utc", "dive start (UTC)", None), ("duration_s", "duration (h)", 2),
    ("range_wpt_m", "|W - L| (km)", 2), ("actual_error_m", "surfacing error (m)", 0),
    ("range_glider_m", "L to A_glider (m)", 0), ("range_ocean_m", "L to A_ocean (m)", 0),
    ("pred_glider_miss_m", "predicted miss, A_glider (m)", 0), ("ukf_semi_major_m", "UKF 3-sigma a (m)", 0),
    ("ukf_semi_minor_m", "UKF 3-sigma b (m)", 0), ("flags", "flags", None),
)
_SCALE = {"duration_s": 1 / 3600.0, "range_wpt_m": 1e-3}


def _e(x) -> str:
    return html.escape(str(x))


def _num(x: float, digits: int) -> str:
    return "" if x is None or not np.isfinite(x) else f"{x:.{digits}f}"


def _page(title: str, body: list[str]) -> str:
    return "\n".join(["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
                      f"<title>{_e(title)}</title><style>{STYLE}</style></head><body>", *body,
                      f"<script>{SORT_JS}</script>", "</body></html>", ""])


def _table(caption: str, header: list[str], rows: list[list[str]], sortable: bool = False, raw: bool = False) -> str:
    """An HTML table; cells are escaped unless ``raw``."""
    cell = (lambda c: c) if raw else _e
    out = [f'<table{" class=sortable" if sortable else ""}><caption>{_e(caption)}</caption>',
           "<thead><tr>" + "".join(f"<th>{_e(h)}</th>" for h in header) + "</tr></thead><tbody>"]
    out += ["<tr>" + "".join(f"<td>{cell(c)}</td>" for c in r) + "</tr>" for r in rows]
    return "\n".join(out + ["</tbody></table>"])


def _stat_tables(stats: pd.DataFrame, scope: str) -> list[str]:
    """Tables 1-3, the method pairs, the surfacing error and the heading offset of one scope."""
    got = scope_values(stats, scope)
    return [_stat_table(got, t) for t in (*difference_tables(stats), SURFACING, HEADING)]


def _stat_table(got: dict[tuple[str, str], tuple[float, float]], table: str) -> str:
    """One table of a scope's :func:`~pipeline.reports.tables.scope_values`, statistics down."""
    names = list(STATISTICS) + ["n"] + sorted(x for t, x in got if t == table and x.startswith("excluded_"))

    def value(name: str, col: str) -> str:
        if (table, name) not in got:
            return ""
        digits = 0 if name == "n" or name.startswith("excluded_") else (1 if table == SURFACING else 2)
        return _num(float(got[table, name][0 if col == "range_m" else 1]), digits)

    if table == SURFACING:
        header = ["statistic", "surfacing error (m)", "per km of segment (m/km)"]
        rows = [[n.replace("_", " "), value(n, "range_m"), value(f"{n}_per_km", "range_m")] for n in names]
    elif table == HEADING:
        header, rows = ["statistic", "offset (deg)"], [[n.replace("_", " "), value(n, "bearing_deg")] for n in names]
    else:
        header = ["statistic", "range difference (m)", "bearing difference (deg)"]
        rows = [[n.replace("_", " "), value(n, "range_m"), value(n, "bearing_deg")] for n in names]
    return _table(_caption(table), header, rows)


def _caption(table: str) -> str:
    """The caption of a table: :data:`TABLE_CAPTIONS`, or that of a method pair ``pair:<a>:<b>``."""
    if table in TABLE_CAPTIONS:
        return TABLE_CAPTIONS[table]
    _, a, b = table.split(":")
    return (f"Method pair {a} - {b} ([report] pairs): range and bearing from L to A_{a} minus those from L to "
            f"A_{b}, over the dives both methods aimed.")


def _counts(values: pd.Series) -> list[list[str]]:
    counts = values[values != ""].value_counts().sort_index()
    return [[str(k), str(int(v))] for k, v in counts.items()]


def _summary(deployment_dir: Path, replay_df: pd.DataFrame, sources: str) -> list[str]:
    """The deployment at a glance: gliders, missions, dives, surfacings by reason, exclusions."""
    surf, segs, rej = (read_table(p) if (p := DeploymentLayout(deployment_dir).table(t)).is_file() else None
                       for t in (SURFACINGS, SEGMENTS, REJECTS))
    gliders = sorted(set(replay_df["glider"]) | (set(surf["glider"]) if surf is not None else set()))
    rows = [["ocean source", sources], ["gliders", ", ".join(gliders)],
            ["missions", str(replay_df["mission"].nunique())],
            ["dives (segments replayed)", str(len(replay_df))],
            ["segments ingested", str(len(segs)) if segs is not None else "not found"],
            ["surfacings", str(len(surf)) if surf is not None else "not found"],
            ["rejected input records", str(len(rej)) if rej is not None else "not found"]]
    out = ["<h2 id=summary>Summary</h2>", _table("The deployment at a glance.", ["what", "value"], rows)]
    if surf is not None:
        column = "surface_reason" if "surface_reason" in surf.columns else "because"
        reasons = surf[column].fillna("").astype(str).replace("", "(not recorded)")
        out.append(_table(f"Surfacings by reason (column {column} of surfacings.parquet).", ["reason", "surfacings"],
                          _counts(reasons)))
    flags = replay_df["flags"].fillna("").str.split(";").explode().fillna("")
    rows = _counts(flags)
    out.append(_table("Segments carrying each flag (a flagged segment is left out of the comparisons the flag "
                      "concerns; docs/statistics.md).", ["flag", "segments"], rows or [["(none)", "0"]]))
    if rej is not None and len(rej):
        out.append(_table("Rejected input records by kind and reason.", ["kind: reason", "records"],
                          _counts(rej["kind"].astype(str) + ": " + rej["reason"].astype(str).str.slice(0, 80))))
    return out


def _figure(src: str, caption: str) -> str:
    return f'<figure><img src="{_e(src)}" alt="{_e(caption)}"><figcaption>{_e(caption)}</figcaption></figure>'


def _href(target: Path, page: Path) -> str:
    """The link from ``page`` to ``target`` (both layout paths), relative, with ``/``."""
    return _e(Path(os.path.relpath(target, page.parent)).as_posix())


def _replay_links(layout: DeploymentLayout, mission: str, page: Path) -> list[str]:
    """Links to a mission's ``.rrd`` / ``.mcap`` (those that exist) with the command that opens each."""
    out = []
    rrd, mcap = (layout.export_file(mission, get(name).suffix) for name in ("rrd", "mcap"))
    if rrd.is_file():
        out.append(f'<li><a href="{_href(rrd, page)}">{_e(rrd.name)}</a> (Rerun): '
                   f"<code>python -m pipeline view {_e(layout.root)} --mission {_e(mission)}</code> or "
                   f"<code>rerun {_e(rrd)}</code></li>")
    if mcap.is_file():
        fox = layout.foxglove_layout
        lay = f' with the layout <a href="{_href(fox, page)}">{fox.name}</a>' if fox.is_file() else ""
        out.append(f'<li><a href="{_href(mcap, page)}">{_e(mcap.name)}</a> (MCAP): open it in Foxglove '
                   f"(File, Open local file){lay}; check it with <code>mcap info {_e(mcap)}</code></li>")
    if not out:
        return ["<p class=warn>No replay files yet (run the export stage: "
                f"<code>python -m pipeline export {_e(layout.root)} --mission {_e(mission)}</code>).</p>"]
    return ["<ul>", *out, "</ul>"]


def _segments_table(rows: pd.DataFrame) -> str:
    header = [h for _, h, _ in SEGMENT_COLUMNS]
    rows = rows.sort_values("segment_id")
    columns = []  # the cells column by column (a row at a time costs a Series per row)
    for col, _, digits in SEGMENT_COLUMNS:
        values = rows[col].tolist()
        if digits is not None:
            scale = _SCALE.get(col, 1.0)
            columns.append([_e(_num(float(v) * scale, digits)) for v in values])
        elif col.endswith("_utc"):
            columns.append([_e(pd.Timestamp(v).strftime("%Y-%m-%d %H:%M:%S") if pd.notna(v) else "") for v in values])
        else:
            columns.append([_e("" if pd.isna(v) else str(v)) for v in values])
    body = [list(cells) for cells in zip(*columns)]
    return _table("Segments of the mission (click a column header to sort).", header, body, sortable=True, raw=True)


def _mission_page(layout: DeploymentLayout, mission: str, rows: pd.DataFrame, stats: pd.DataFrame) -> str:
    name = layout.name
    page = layout.mission_page(mission)
    body = [f'<nav><a href="{_href(layout.report_index, page)}">{_e(name)}: index</a></nav>',
            f"<h1>Mission {_e(mission)} ({len(rows)} segments)</h1>", "<h2>Replays</h2>",
            *_replay_links(layout, mission, page)]
    fig = layout.figure(f"map_{mission}")
    if fig.is_file():
        body += ["<h2>Map</h2>", _figure(_href(fig, page), f"Map of {mission}: GPS fixes, waypoints, "
                                         "every aiming method's aim points, predicted surfacings, UKF 3-sigma ellipses.")]
    body += ["<h2>Segments</h2>", _segments_table(rows), "<h2>Tables 1-3</h2>"]
    body += _stat_tables(stats, mission)
    return _page(f"{name}: {mission}", body)


def _write(path: Path, text: str) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return path


def write_html(deployment_dir: Path, replay_df: pd.DataFrame, stats: pd.DataFrame, sources: str) -> list[Path]:
    """Write ``reports/index.html`` and ``reports/missions/<mission>.html`` (figures must exist).

    Parameters
    ----------
    deployment_dir : Path
        ``DIR/<dep>``; reads its surfacings/segments/rejects tables and ``replays/``.
    replay_df : pandas.DataFrame
        Replay rows of every mission (schema REPLAY).
    stats : pandas.DataFrame
        :func:`pipeline.reports.tables.tables` of ``replay_df``.
    sources : str
        The ocean sources, "(synthetic)" marked.

    Returns
    -------
    list of Path
        The pages written.
    """
    deployment_dir = Path(deployment_dir)
    layout = DeploymentLayout(deployment_dir)
    index = layout.report_index
    name = deployment_dir.name
    missions = sorted(str(m) for m in replay_df["mission"].unique())
    synthetic = synthetic_label(replay_df)
    body = [f"<h1>Deployment {_e(name)}: aiming replay{_e(synthetic)}</h1>",
            '<nav><a href="#summary">summary</a><a href="#missions">missions</a><a href="#tables">tables</a>'
            '<a href="#figures">figures</a></nav>', *_summary(deployment_dir, replay_df, sources),
            "<h2 id=missions>Missions</h2>"]
    mrows = []
    for m in missions:
        rows = replay_df[replay_df["mission"] == m]
        files = " ".join(f'<a href="{_href(p, index)}">{f.suffix}</a>' for f in formats("mission")
                         if (p := layout.export_file(m, f.suffix)).is_file())
        mrows.append([f'<a href="{_href(layout.mission_page(m), index)}">{_e(m)}</a>', _e(rows["glider"].iloc[0]), str(len(rows)),
                      _e(pd.Timestamp(rows["start_time_utc"].min()).strftime("%Y-%m-%d %H:%M")),
                      _e(pd.Timestamp(rows["end_time_utc"].max()).strftime("%Y-%m-%d %H:%M")), files or "none yet"])
    body.append(_table("Missions: each links to its page (map, segments, replays).",
                       ["mission", "glider", "segments", "first dive (UTC)", "last surfacing (UTC)", "replays"],
                       mrows, sortable=True, raw=True))
    body += ["<h2 id=tables>Tables 1-3 (deployment)</h2>",
             "<p>Differences are X - Y, signed: range in metres, bearing wrapped to [-180, 180) degrees. "
             "Per-mission tables are on each mission's page. The same numbers: "
             + ", ".join(f'<a href="{_href(t, index)}">{_e(t.name)}</a>'
                         for t in map(layout.report_table, REPORT_TABLE_FORMATS)) + ".</p>"]
    body += _stat_tables(stats, "deployment")
    body.append("<h2 id=figures>Figures</h2>")
    for stem, caption in CAPTIONS.items():
        if layout.figure(stem).is_file():
            body.append(_figure(_href(layout.figure(stem), index), caption))
    paths = [_write(index, _page(f"{name}: aiming replay", body))]
    for m in missions:
        page = _mission_page(layout, m, replay_df[replay_df["mission"] == m], stats)
        paths.append(_write(layout.mission_page(m), page))
    for stale in layout.mission_pages():  # a mission that left the deployment
        if stale.stem not in missions:
            os.unlink(stale)
    return paths
