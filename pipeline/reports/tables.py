"""The paper's Tables 1-3 and the headline surfacing error, from the replay rows; the same
statistics for any pair of aiming methods a descriptor lists (``[report] pairs``).

Range difference = range(L, X) - range(L, Y) (m, signed); bearing difference =
bearing(L, X) - bearing(L, Y) wrapped to [-180, 180) (deg). See ``docs/statistics.md``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from pipeline import geo
from pipeline.aiming.points import status, values
from pipeline.io import atomic_path
from pipeline.layout import REPORT_TABLE_FORMATS, report_table_file
from pipeline.reports.firmware import dr_error_rows, firmware_rows
from pipeline.reports.firmware import markdown as firmware_markdown
from pipeline.reports.methods import markdown as methods_markdown
from pipeline.reports.methods import method_rows, scored
from pipeline.schema import REPORT_TABLES

#: table -> (X, Y, title): X and Y name the replay columns range_<x>_m / bearing_<x>_deg
TABLES: dict[str, tuple[str, str, str]] = {
    "table1": ("ocean", "glider", "Table 1: L to A_ocean against L to A_glider"),
    "table2": ("glider", "wpt", "Table 2: L to A_glider against L to W"),
    "table3": ("ocean", "wpt", "Table 3: L to A_ocean against L to W"),
}
SURFACING = "surfacing_error"
#: replayed on-board bearing minus the glider's measured heading on the dive
HEADING = "heading_offset"
STATISTICS = ("median", "min", "max", "mean", "std")

#: flags that exclude a row from a comparison involving each quantity, in reporting order
_EXCLUDE: dict[str, tuple[str, ...]] = {
    "wpt": ("not_a_dive", "no_start_fix", "no_waypoint", "wpt_out_of_reach"),
    "glider": ("not_a_dive", "no_start_fix", "no_waypoint", "wpt_out_of_reach", "no_current_estimate",
               "no_onboard_solution"),
    "ocean": ("not_a_dive", "no_start_fix", "no_waypoint", "wpt_out_of_reach", "outside_ocean", "not_converged"),
    SURFACING: ("not_a_dive", "no_waypoint", "no_end_fix", "wpt_out_of_reach"),
    HEADING: ("not_a_dive", "no_start_fix", "no_waypoint", "wpt_out_of_reach", "no_current_estimate",
              "no_onboard_solution"),
}
#: a row left out for several reasons counts under the first of them in this order
_PRIORITY = ("not_a_dive", "no_start_fix", "no_waypoint", "no_end_fix", "wpt_out_of_reach", "outside_ocean",
             "not_converged", "no_current_estimate", "no_onboard_solution")
#: the surfacing error |fix - W| measures navigation only where the glider surfaced because it
#: arrived; the others (timer, yo count, ...) get their own rows: surfacing_error_<reason>
ARRIVAL = "waypoint"
COLUMNS = REPORT_TABLES.names


def differences(replay_df: pd.DataFrame, table: str) -> tuple[np.ndarray, np.ndarray]:
    """Signed range (m) and wrapped bearing (deg) differences X - Y of ``table`` for every row."""
    x, y, _ = TABLES[table]
    rng = replay_df[f"range_{x}_m"].to_numpy(float) - replay_df[f"range_{y}_m"].to_numpy(float)
    brg = geo.wrap180(replay_df[f"bearing_{x}_deg"].to_numpy(float) - replay_df[f"bearing_{y}_deg"].to_numpy(float))
    return rng, brg


def exclusions(replay_df: pd.DataFrame, quantities: tuple[str, ...]) -> pd.Series:
    """Why each row is left out of a comparison of ``quantities`` ('' = included): the first
    excluding flag, else ``not_finite`` when a value is missing."""
    flags = replay_df["flags"].fillna("").str.split(";")
    order = [f for f in _PRIORITY if any(f in _EXCLUDE[q] for q in quantities)]
    reason = flags.map(lambda fs: next((f for f in order if f in fs), ""))
    return reason.astype(object)


def pair_table(a: str, b: str) -> str:
    """The ``table`` name of the pair of methods (a, b): ``pair:<a>:<b>``."""
    return f"pair:{a}:{b}"


def pair_differences(replay_df: pd.DataFrame, aims: pd.DataFrame | None, a: str,
                     b: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Range (m) and wrapped bearing (deg) differences A_a - A_b per replay row, as Tables 1-3
    compute them, and why each row is left out ('' = included).

    A method's range and bearing from L are its REPLAY columns where the replay has them
    (``glider``, ``ocean``), else its AIMS rows (:mod:`pipeline.aiming.points`). A row is left out
    for the flags that exclude it from every table (no dive, no L, no W, W out of reach), for the
    paper methods' own flags (as in Tables 1-3), then where a method did not aim:
    ``<method>_<status>`` (``tidal_no_forecast``, ``glider_no_solution``, ``toy_no_aim``, ...).
    """
    rng = values(replay_df, aims, a, "range_m") - values(replay_df, aims, b, "range_m")
    brg = geo.wrap180(values(replay_df, aims, a, "bearing_deg") - values(replay_df, aims, b, "bearing_deg"))
    reason = exclusions(replay_df, ("wpt",) + tuple(m for m in (a, b) if m in _EXCLUDE)).to_numpy(object)
    for m in (a, b):
        st = status(replay_df, aims, m)
        reason = np.where((reason == "") & (st != "ok"), np.char.add(f"{m}_", st.astype(str)), reason).astype(object)
    return rng, brg, reason


def surface_reasons(replay_df: pd.DataFrame) -> np.ndarray:
    """Why the glider surfaced at the end of each segment (``unknown`` where not known)."""
    if "surface_reason" not in replay_df:
        return np.full(len(replay_df), "unknown", dtype=object)
    return replay_df["surface_reason"].fillna("unknown").replace("", "unknown").to_numpy(object)


def _stats(values: np.ndarray) -> dict[str, float]:
    v = values[np.isfinite(values)]
    if v.size == 0:
        return dict.fromkeys(STATISTICS, np.nan)
    return {"median": float(np.median(v)), "min": float(v.min()), "max": float(v.max()),
            "mean": float(v.mean()), "std": float(v.std(ddof=1)) if v.size > 1 else np.nan}


def _difference_rows(scope: str, table: str, rng: np.ndarray, brg: np.ndarray, reason: np.ndarray) -> list[dict]:
    """The statistics of Tables 1-3 of one table's differences over the rows without a ``reason``."""
    reason = np.where((reason == "") & ~(np.isfinite(rng) & np.isfinite(brg)), "not_finite", reason)
    keep = reason == ""
    sr, sb = _stats(rng[keep]), _stats(brg[keep])
    rows = [dict(scope=scope, table=table, statistic=s, range_m=sr[s], bearing_deg=sb[s]) for s in STATISTICS]
    rows.append(dict(scope=scope, table=table, statistic="n", range_m=float(keep.sum()), bearing_deg=float(keep.sum())))
    for why, count in pd.Series(reason[~keep]).value_counts().sort_index().items():
        rows.append(dict(scope=scope, table=table, statistic=f"excluded_{why}", range_m=float(count),
                         bearing_deg=float(count)))
    return rows


def _pair_rows(scope: str, df: pd.DataFrame, aims: pd.DataFrame | None, pairs) -> list[dict]:
    return [row for a, b in pairs for row in _difference_rows(scope, pair_table(a, b), *pair_differences(df, aims, a, b))]


def _scope_rows(scope: str, df: pd.DataFrame) -> list[dict]:
    rows = []

    def add(table, statistic, range_m, bearing_deg):
        rows.append(dict(scope=scope, table=table, statistic=statistic, range_m=range_m, bearing_deg=bearing_deg))

    for table, (x, y, _) in TABLES.items():
        rows += _difference_rows(scope, table, *differences(df, table), exclusions(df, (x, y)).to_numpy(object))
    err = df["actual_error_m"].to_numpy(float)
    length_km = df["range_wpt_m"].to_numpy(float) / 1000.0
    flagged = exclusions(df, (SURFACING,)).to_numpy(object)
    flagged = np.where((flagged == "") & ~np.isfinite(err), "not_finite", flagged)
    per_km = np.where(length_km > 0, err / np.where(length_km > 0, length_km, 1.0), np.nan)
    why = surface_reasons(df)
    other = np.array([f"surfaced_{w}" for w in why], dtype=object)  # e.g. excluded_surfaced_timer
    for surfaced in [ARRIVAL] + sorted(set(why[why != ARRIVAL])):
        table = SURFACING if surfaced == ARRIVAL else f"{SURFACING}_{surfaced}"
        reason = np.where(flagged != "", flagged, np.where(why == surfaced, "", other))
        keep = reason == ""
        se, sk = _stats(err[keep]), _stats(per_km[keep])
        for s in STATISTICS:
            add(table, s, se[s], np.nan)
            add(table, f"{s}_per_km", sk[s], np.nan)
        add(table, "n", float(keep.sum()), np.nan)
        if surfaced == ARRIVAL:
            for name, count in pd.Series(reason[~keep]).value_counts().sort_index().items():
                add(table, f"excluded_{name}", float(count), np.nan)
        add(table, "n_segments", float(len(df)), np.nan)
    offset = df["heading_offset_deg"].to_numpy(float)
    reason = exclusions(df, (HEADING,)).to_numpy(object)
    reason = np.where((reason == "") & ~np.isfinite(offset), "no_heading", reason)
    keep = reason == ""
    sh = _stats(offset[keep])
    for s in STATISTICS:
        add(HEADING, s, np.nan, sh[s])
    add(HEADING, "n", np.nan, float(keep.sum()))
    for why, count in pd.Series(reason[~keep]).value_counts().sort_index().items():
        add(HEADING, f"excluded_{why}", np.nan, float(count))
    return rows + firmware_rows(scope, df) + dr_error_rows(scope, df)


def tables(replay_df: pd.DataFrame, aims: pd.DataFrame | None = None,
           pairs: tuple[tuple[str, str], ...] = ()) -> pd.DataFrame:
    """Statistics of Tables 1-3 and the surfacing error, per mission and for the deployment.

    Parameters
    ----------
    replay_df : pandas.DataFrame
        Rows of schema REPLAY (one or more missions).
    aims : pandas.DataFrame, optional
        Rows of schema AIMS, for table ``methods`` (:mod:`pipeline.reports.methods`) and the pairs.
    pairs : tuple of (str, str)
        Pairs (a, b) of registered aiming methods: table ``pair:<a>:<b>`` holds the statistics of
        Tables 1-3 for L to A_a against L to A_b (:func:`pair_differences`).

    Returns
    -------
    pandas.DataFrame
        Columns ``scope`` ("deployment" or the mission id), ``table`` (table1, table2, table3,
        pair:<a>:<b>, surfacing_error, heading_offset, ...), ``statistic`` (median, min, max, mean, std, n,
        excluded_<reason>; for the surfacing error also <stat>_per_km and n_segments),
        ``range_m`` (m; m per km for *_per_km; a count for n / excluded_*; NaN for the heading
        offset), ``bearing_deg`` (deg; a count for n / excluded_*; NaN for the surfacing error).
    """
    miss = scored(aims, replay_df) if aims is not None else pd.DataFrame()
    rows = _scope_rows("deployment", replay_df) + _pair_rows("deployment", replay_df, aims, pairs)
    rows += method_rows("deployment", miss)
    for mission, df in replay_df.groupby("mission", sort=True):
        rows += _scope_rows(str(mission), df) + _pair_rows(str(mission), df, aims, pairs)
        if len(miss):
            rows += method_rows(str(mission), miss.xs(mission, level="mission", drop_level=False)
                                if mission in miss.index.get_level_values("mission") else miss.iloc[:0])
    return pd.DataFrame(rows, columns=COLUMNS)


def _fmt(x: float, digits: int) -> str:
    return "" if not np.isfinite(x) else (f"{x:.0f}" if float(x).is_integer() and abs(x) >= 1000 else f"{x:.{digits}f}")


def difference_tables(stats: pd.DataFrame) -> list[str]:
    """Tables 1-3, then the method pairs the statistics hold."""
    return list(TABLES) + [str(t) for t in stats["table"].unique() if str(t).startswith("pair:")]


def scope_values(stats: pd.DataFrame, scope: str) -> dict[tuple[str, str], tuple[float, float]]:
    """(table, statistic) -> (range_m, bearing_deg) of one scope's statistics (the first row of each)."""
    s = stats[stats["scope"] == scope]
    out: dict[tuple[str, str], tuple[float, float]] = {}
    for key, value in zip(zip(s["table"], s["statistic"]), zip(s["range_m"].to_numpy(float),
                                                                 s["bearing_deg"].to_numpy(float))):
        out.setdefault(key, value)
    return out


def _grid(stats: pd.DataFrame, scope: str) -> tuple[list[str], list[list[str]]]:
    """One scope as a header + rows grid: statistics down, each table's range and bearing across."""
    got = scope_values(stats, scope)
    header = ["statistic"]
    shown = difference_tables(stats)
    for t in shown:
        header += [f"{t} range (m)", f"{t} bearing (deg)"]
    header += ["surfacing error (m)", "per km (m/km)", "heading offset (deg)"]
    names = list(STATISTICS) + ["n"] + sorted({x for _, x in got if x.startswith("excluded_")})

    def cell(table: str, statistic: str, column: int, digits: int) -> str:
        return _fmt(got[table, statistic][column], digits) if (table, statistic) in got else ""

    body = []
    for name in names:
        row = [name]
        digits = 0 if name == "n" or name.startswith("excluded_") else 2
        for t in shown:
            row += [cell(t, name, 0, digits), cell(t, name, 1, digits)]
        digits = 0 if name == "n" or name.startswith("excluded_") else 1
        row += [cell(SURFACING, name, 0, digits), cell(SURFACING, f"{name}_per_km", 0, digits),
                cell(HEADING, name, 1, digits)]
        body.append(row)
    return header, body


def _scopes(stats: pd.DataFrame) -> list[str]:
    return ["deployment"] + sorted(set(stats["scope"]) - {"deployment"})


def _n_segments(stats: pd.DataFrame, scope: str) -> int:
    hit = stats[(stats["scope"] == scope) & (stats["statistic"] == "n_segments")]
    return int(hit["range_m"].iloc[0]) if len(hit) else 0


def to_markdown(stats: pd.DataFrame, sources: str, replay_df: pd.DataFrame | None = None) -> str:
    """The statistics as Markdown: one table per scope."""
    out = ["# Aiming replay: Tables 1-3", "",
           "Range difference = range(L, X) - range(L, Y) (m); bearing difference wrapped to [-180, 180) deg.",
           "; ".join(f"{k}: {v[2].split(': ')[1]}" for k, v in TABLES.items()) + ".",
           *[f"{t}: L to A_{t.split(':')[1]} against L to A_{t.split(':')[2]}, the same statistics over the dives "
             "both methods aimed." for t in difference_tables(stats)[len(TABLES):]],
           "Surfacing error = |first fix after surfacing - W|, over the dives that surfaced because they "
           "arrived (surface_reason = waypoint); the dives that surfaced for another reason (timer, yo count, ...) "
           f"are summarised apart: their error says nothing about navigation. Ocean source: {sources}.", ""]
    for scope in _scopes(stats):
        header, body = _grid(stats, scope)
        out += [f"## {scope} ({_n_segments(stats, scope)} segments)", "",
                "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        out += ["| " + " | ".join(r) + " |" for r in body]
        out += [""] + _by_reason(stats, scope)
        out += methods_markdown(stats, scope)
        if replay_df is not None:
            out += firmware_markdown(stats, replay_df, scope)
    return "\n".join(out)


def _by_reason(stats: pd.DataFrame, scope: str) -> list[str]:
    """Markdown rows of the surfacing error per reason the glider surfaced (arrivals first)."""
    s = stats[(stats["scope"] == scope) & stats["table"].str.startswith(SURFACING)]
    tables = [SURFACING] + sorted(set(s["table"]) - {SURFACING})
    out = ["| surfaced because | n | median (m) | median per km (m/km) |", "|---|---|---|---|"]
    for t in tables:
        get = s[s["table"] == t].set_index("statistic")["range_m"]
        why = ARRIVAL if t == SURFACING else t[len(SURFACING) + 1:]
        out.append(f"| {why} | {_fmt(get.get('n', np.nan), 0)} | {_fmt(get.get('median', np.nan), 1)} | "
                   f"{_fmt(get.get('median_per_km', np.nan), 1)} |")
    return out + [""]


def _tex_escape(s: str) -> str:
    return s.replace("\\", r"\textbackslash{}").replace("_", r"\_").replace("%", r"\%").replace("&", r"\&")


def to_latex(stats: pd.DataFrame) -> str:
    """The statistics as LaTeX tabulars (booktabs), one per scope."""
    out = ["% generated by pipeline.reports.tables; needs \\usepackage{booktabs}"]
    for scope in _scopes(stats):
        header, body = _grid(stats, scope)
        out += [r"\begin{table}[ht]\centering\small",
                rf"\caption{{{_tex_escape(scope)} ({_n_segments(stats, scope)} segments)}}",
                r"\begin{tabular}{l" + "r" * (len(header) - 1) + "}", r"\toprule",
                " & ".join(_tex_escape(h) for h in header) + r" \\", r"\midrule"]
        out += [" & ".join(_tex_escape(c) for c in r) + r" \\" for r in body]
        out += [r"\bottomrule", r"\end{tabular}", r"\end{table}", ""]
    return "\n".join(out)


def write_tables(stats: pd.DataFrame, out_dir: Path, sources: str, replay_df: pd.DataFrame | None = None) -> list[Path]:
    """Write ``tables.csv``, ``tables.md`` and ``tables.tex`` into ``out_dir`` atomically
    (``replay_df``: the rows, for the worst reproduced dives listed in ``tables.md``)."""
    out_dir = Path(out_dir)
    paths = []
    text = {"csv": lambda: stats.to_csv(index=False), "md": lambda: to_markdown(stats, sources, replay_df),
            "tex": lambda: to_latex(stats)}
    for fmt in REPORT_TABLE_FORMATS:
        with atomic_path(report_table_file(out_dir, fmt)) as tmp:
            tmp.write_text(text[fmt]())
        paths.append(report_table_file(out_dir, fmt))
    return paths
