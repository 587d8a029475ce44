"""Does the virtual glider behave like the real ones? The same navigation statistics computed on
the simulator's truth table and on a real deployment's ingested segments.

* **DR error per km**: |first fix - dead-reckoned position on arrival| (the firmware's own DR
  error, ``dr_error_m`` of ingest) per km flown through the water (speed x time under water);
* **arrival surfacing error**: |first fix - W| of the dives that surfaced because they reached
  the waypoint (``surface_reason`` / ``because`` = waypoint), in m and per km of |W - L|.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from pipeline import geo

#: the statistics (column names of :func:`truth_statistics` / :func:`segment_statistics`)
STATISTICS = ("n_dives", "dr_error_m_per_km_median", "dr_error_m_per_km_p90", "n_arrivals",
              "arrival_error_m_median", "arrival_error_m_per_km_median")


def _summary(source: str, dr_per_km: np.ndarray, arrival_m: np.ndarray, arrival_per_km: np.ndarray) -> dict:
    def q(x, p):
        x = x[np.isfinite(x)]
        return float(np.percentile(x, p)) if x.size else float("nan")

    return {"source": source, "n_dives": int(np.isfinite(dr_per_km).sum()),
            "dr_error_m_per_km_median": q(dr_per_km, 50), "dr_error_m_per_km_p90": q(dr_per_km, 90),
            "n_arrivals": int(np.isfinite(arrival_m).sum()), "arrival_error_m_median": q(arrival_m, 50),
            "arrival_error_m_per_km_median": q(arrival_per_km, 50)}


def truth_statistics(truth: pd.DataFrame, source: str) -> dict:
    """The statistics of a simulator truth table (:data:`pipeline.schema.TRUTH` rows)."""
    keys = [k for k in ("seed", "model_error_mps", "mission", "aim_method") if k in truth]
    df = truth.sort_values([*keys, "surfacing_id"], kind="stable")
    nxt = df.groupby(keys, dropna=False)  # the arrival row after each dive
    dr_lat, dr_lon = nxt["dr_lat_deg"].shift(-1), nxt["dr_lon_deg"].shift(-1)
    fix_lat, fix_lon = nxt["fix_lat_deg"].shift(-1), nxt["fix_lon_deg"].shift(-1)
    because = nxt["because"].shift(-1)
    ok = dr_lat.notna().to_numpy()
    dr_m = np.full(len(df), np.nan)
    dr_m[ok] = geo.inverse(dr_lat[ok], dr_lon[ok], fix_lat[ok], fix_lon[ok])[0]
    flown_km = df["true_speed_mps"].to_numpy(float) * df["dive_duration_s"].to_numpy(float) / 1000.0
    arr = ok & (because == "waypoint").to_numpy()
    arr_m = np.full(len(df), np.nan)
    arr_m[arr] = geo.inverse(fix_lat[arr], fix_lon[arr], df["wpt_lat_deg"][arr], df["wpt_lon_deg"][arr])[0]
    seg_km = geo.inverse(df["fix_lat_deg"], df["fix_lon_deg"], df["wpt_lat_deg"], df["wpt_lon_deg"])[0] / 1000.0
    return _summary(source, dr_m / flown_km, arr_m, arr_m / seg_km)


def segment_statistics(segments: pd.DataFrame, source: str) -> dict:
    """The statistics of a real deployment's ingested :data:`pipeline.schema.SEGMENTS` rows
    (dives only, ``is_dive``)."""
    s = segments[segments["is_dive"].fillna(False).astype(bool)] if "is_dive" in segments else segments
    flown_km = s["avg_speed_mps"].to_numpy(float) * s["underwater_s"].to_numpy(float) / 1000.0
    arr = (s["surface_reason"] == "waypoint").to_numpy() & s["wpt_lat_deg"].notna().to_numpy()
    arr_m = np.full(len(s), np.nan)
    arr_m[arr] = geo.inverse(s["end_lat_deg"][arr], s["end_lon_deg"][arr], s["wpt_lat_deg"][arr],
                             s["wpt_lon_deg"][arr])[0]
    return _summary(source, s["dr_error_m"].to_numpy(float) / flown_km, arr_m,
                    arr_m / (s["range_wpt_m"].to_numpy(float) / 1000.0))


def markdown(rows: list[dict]) -> str:
    """The statistics side by side as a Markdown table."""
    head = ("| source | dives | DR error median (m/km) | DR error p90 (m/km) | arrivals | arrival error median (m) "
            "| arrival error median (m/km) |\n|---|---|---|---|---|---|---|\n")
    return head + "".join(
        f"| {r['source']} | {r['n_dives']} | {r['dr_error_m_per_km_median']:.0f} | {r['dr_error_m_per_km_p90']:.0f} | "
        f"{r['n_arrivals']} | {r['arrival_error_m_median']:.0f} | {r['arrival_error_m_per_km_median']:.0f} |\n"
        for r in rows)
