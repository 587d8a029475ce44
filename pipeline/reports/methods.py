"""Which aiming method would have aimed a deployment best, scored on the real dives: the
realised miss of each registered method (AIMS rows, ``docs/aiming.md``) in table ``methods``."""

from __future__ import annotations

import numpy as np
import pandas as pd

METHODS_TABLE = "methods"
#: the forecast every other method is compared with, and the bound that is not a forecast
BASELINE, BOUND = "persistence", "oracle"


def scored(aims: pd.DataFrame, replay_df: pd.DataFrame) -> pd.DataFrame:
    """Realised misses as a (segment x method) frame over the dives the tables score (not a
    dive, no waypoint, no start fix or out of reach: left out)."""
    if aims.empty:
        return pd.DataFrame()
    flags = replay_df.set_index(["mission", "segment_id"])["flags"].fillna("")
    bad = flags.str.contains("not_a_dive|no_waypoint|no_start_fix|wpt_out_of_reach")
    wide = aims.pivot_table(index=["mission", "segment_id"], columns="method", values="realised_miss_m",
                            aggfunc="first", dropna=False)
    keep = ~bad.reindex(wide.index).fillna(True).to_numpy(bool)
    order = list(dict.fromkeys(aims["method"]))
    return wide[keep][[m for m in order if m in wide.columns]]


def method_rows(scope: str, miss: pd.DataFrame) -> list[dict]:
    """Rows of table ``methods`` (values in ``range_m``), statistic ``<method>:<name>``: ``n``,
    ``median_realised_miss_m``; ``median_improvement_m`` over persistence (its miss minus the
    method's, over the dives both aimed); ``fraction_won``, ``median_common_m`` and ``n_common``
    over the dives every method with any aim could aim (the oracle, the bound, left out of the
    contest)."""
    rows = []
    if miss.empty:
        return rows

    def add(method, name, value):
        rows.append(dict(scope=scope, table=METHODS_TABLE, statistic=f"{method}:{name}", range_m=float(value),
                         bearing_deg=np.nan))

    names = list(miss.columns)
    v = miss.to_numpy(float)  # (dives, methods), NaN where a method did not aim
    aimed = ~np.isnan(v)
    contestants = [j for j, m in enumerate(names) if m != BOUND and np.isfinite(v[:, j]).any()]
    # the dives every contestant aimed
    common = v[aimed[:, contestants].all(axis=1)][:, contestants] if contestants else np.empty((0, 0))
    winners = np.argmin(common, axis=1) if len(common) else np.array([], int)  # the first of equal misses
    base = names.index(BASELINE) if BASELINE in names else None
    for j, m in enumerate(names):
        add(m, "n", np.isfinite(v[:, j]).sum())
        add(m, "median_realised_miss_m", np.nanmedian(v[:, j]) if np.isfinite(v[:, j]).any() else np.nan)
        if base is not None:
            both = aimed[:, base] & aimed[:, j]
            with np.errstate(invalid="ignore"):  # inf - inf
                add(m, "median_improvement_m", np.median(v[both, base] - v[both, j]) if both.any() else np.nan)
        if j in contestants:
            k = contestants.index(j)
            add(m, "fraction_won", (winners == k).mean() if len(common) else np.nan)
            add(m, "median_common_m", np.median(common[:, k]) if len(common) else np.nan)
            add(m, "n_common", len(common))
    return rows


def markdown(stats: pd.DataFrame, scope: str) -> list[str]:
    """The "which method would have aimed best" section of one scope."""
    s = stats[(stats["scope"] == scope) & (stats["table"] == METHODS_TABLE)]
    if s.empty:
        return []
    got = s.set_index("statistic")["range_m"]
    names = list(dict.fromkeys(x.split(":")[0] for x in s["statistic"]))

    def val(m, k):
        return got.get(f"{m}:{k}", np.nan)

    def fmt(x, digits=0):
        return "" if not np.isfinite(x) else f"{x:.{digits}f}"

    out = [f"### Aiming methods on the real dives ({scope})", "",
           "Realised miss = |where the glider lands aiming at the method's point in the dive's realised current "
           "(its end-of-dive estimate, depth-uniform) - W|. Improvement = persistence's miss - the method's. "
           "The oracle aims with the realised current itself: the bound no forecast can beat.", "",
           "| method | dives | median realised miss (m) | median improvement over persistence (m) | "
           "on the common dives: median (m) | fraction won |", "|---|---|---|---|---|---|"]
    for m in names:
        out.append(f"| {m} | {fmt(val(m, 'n'))} | {fmt(val(m, 'median_realised_miss_m'))} | "
                   f"{fmt(val(m, 'median_improvement_m'))} | {fmt(val(m, 'median_common_m'))} | "
                   f"{fmt(val(m, 'fraction_won'), 2)} |")
    contest = [m for m in names if m != BOUND and np.isfinite(val(m, "fraction_won"))]
    n_common = val(contest[0], "n_common") if contest else 0
    if contest and n_common:
        best = min(contest, key=lambda m: (val(m, "median_common_m"), -val(m, "fraction_won")))
        base = val(BASELINE, "median_common_m")
        vs = f" against {fmt(base)} m for persistence" if best != BASELINE and np.isfinite(base) else ""
        out += ["", f"On the {int(n_common)} dives every method could aim, **{best}** would have aimed this "
                    f"deployment best: median realised miss {fmt(val(best, 'median_common_m'))} m{vs}; it wins "
                    f"{val(best, 'fraction_won'):.0%} of them."]
    return out + [""]


__all__ = ["METHODS_TABLE", "markdown", "method_rows", "scored"]
