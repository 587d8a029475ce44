"""How well the replay reproduces what the gliders did: the heading controller against the
logged ``c_heading`` (table ``firmware``) and the UKF against the real dead-reckoning errors
(table ``dr_error``, figure ``dr_error.png``). Definitions: ``docs/statistics.md``."""

from __future__ import annotations

import numpy as np
import pandas as pd

#: the table names of tables.csv this module fills
FIRMWARE, DR_ERROR = "firmware", "dr_error"
#: segments listed as the worst reproduced, per scope, in tables.md
N_WORST = 5


def _dives(df: pd.DataFrame) -> pd.DataFrame:
    return df[df["is_dive"].astype("boolean").fillna(False).to_numpy(bool)]


def firmware_rows(scope: str, df: pd.DataFrame) -> list[dict]:
    """Rows of table ``firmware``: dives with c_heading, and the median / 95th percentile of
    their ``heading_residual_rms_deg`` (deg, in ``bearing_deg``)."""
    rms = _dives(df)["heading_residual_rms_deg"].to_numpy(float)
    rms = rms[np.isfinite(rms)]
    stats = {"n_dives": float(len(_dives(df))), "n_with_c_heading": float(rms.size),
             "median_residual_rms": float(np.median(rms)) if rms.size else np.nan,
             "p95_residual_rms": float(np.percentile(rms, 95)) if rms.size else np.nan}
    return [dict(scope=scope, table=FIRMWARE, statistic=k, range_m=np.nan, bearing_deg=v) for k, v in stats.items()]


def _dr_stats(df: pd.DataFrame) -> dict[str, float]:
    err = df["dr_error_m"].to_numpy(float)
    axis = df["dr_ukf_semi_major_m"].to_numpy(float)
    d = df["dr_error_mahalanobis"].to_numpy(float)
    ok = np.isfinite(err) & np.isfinite(axis) & np.isfinite(d)
    return {"n": float(ok.sum()),
            "median_dr_error_m": float(np.median(err[ok])) if ok.any() else np.nan,
            "median_dr_error_over_semi_major": float(np.median(err[ok] / axis[ok])) if ok.any() else np.nan,
            "fraction_in_3sigma": float(np.mean(d[ok] <= 3.0)) if ok.any() else np.nan}


def dr_error_rows(scope: str, df: pd.DataFrame) -> list[dict]:
    """Rows of table ``dr_error`` (values in ``range_m``: m, a ratio or a fraction as named), over
    the dives with a DR position, and again over those with the current correction off
    (``*_correction_off``): there the firmware's DR adds no current at all (docs/ingest.md), so
    the DR error holds the whole drift by the current, not only the error of an estimate."""
    dives = _dives(df)
    off = dives[~dives["current_correction"].astype("boolean").fillna(True).to_numpy(bool)]
    rows = []
    for suffix, part in (("", dives), ("_correction_off", off)):
        rows += [dict(scope=scope, table=DR_ERROR, statistic=k + suffix, range_m=v, bearing_deg=np.nan)
                 for k, v in _dr_stats(part).items()]
    return rows


def markdown(stats: pd.DataFrame, replay_df: pd.DataFrame, scope: str) -> list[str]:
    """The "firmware reproduction" and "dead reckoning against the UKF" sections of one scope."""
    s = stats[stats["scope"] == scope].set_index(["table", "statistic"])

    def get(table, name, col):
        return s[col].get((table, name), np.nan)

    def fmt(x, digits=2):
        return "" if not np.isfinite(x) else f"{x:.{digits}f}"

    out = [f"### Firmware reproduction ({scope})", "",
           "c_heading logged under water against the replayed heading controller (pipeline.glider.steering), "
           "RMS per dive.", "",
           "| dives | with c_heading | median RMS (deg) | 95th percentile (deg) |", "|---|---|---|---|",
           f"| {fmt(get(FIRMWARE, 'n_dives', 'bearing_deg'), 0)} | {fmt(get(FIRMWARE, 'n_with_c_heading', 'bearing_deg'), 0)}"
           f" | {fmt(get(FIRMWARE, 'median_residual_rms', 'bearing_deg'), 3)}"
           f" | {fmt(get(FIRMWARE, 'p95_residual_rms', 'bearing_deg'), 3)} |", ""]
    rows = replay_df if scope == "deployment" else replay_df[replay_df["mission"] == scope]
    worst = _dives(rows).dropna(subset=["heading_residual_rms_deg"]).nlargest(N_WORST, "heading_residual_rms_deg")
    if len(worst):
        out += ["Worst reproduced dives:", "", "| mission | segment | RMS (deg) | max (deg) | records | flags |",
                "|---|---|---|---|---|---|"]
        out += [f"| {r.mission} | {r.segment_id} | {r.heading_residual_rms_deg:.3f} | {r.heading_residual_max_deg:.3f} | "
                f"{r.heading_residual_n} | {r.flags} |" for r in worst.itertuples()]
        out.append("")
    out += [f"### Dead reckoning against the UKF ({scope})", "",
            "DR error = |first fix - DR position on arrival|; the UKF's 3-sigma ellipse of the dive as flown, centred "
            "on the DR position. Real DR errors hold what the DR did not know of the current: with the correction "
            "on, the error of the estimate it dove with; with it off, the whole drift (the firmware's DR then adds "
            "no current). The UKF models neither, so the dives with the correction off are given apart.", "",
            "| dives | n | median DR error (m) | median DR error / semi-major | inside 3 sigma |", "|---|---|---|---|---|"]
    for label, suffix in (("all", ""), ("correction off", "_correction_off")):
        out.append(f"| {label} | {fmt(get(DR_ERROR, 'n' + suffix, 'range_m'), 0)} | "
                   f"{fmt(get(DR_ERROR, 'median_dr_error_m' + suffix, 'range_m'), 0)} | "
                   f"{fmt(get(DR_ERROR, 'median_dr_error_over_semi_major' + suffix, 'range_m'))} | "
                   f"{fmt(get(DR_ERROR, 'fraction_in_3sigma' + suffix, 'range_m'))} |")
    return out + [""]


def dr_error_figure(replay_df: pd.DataFrame):
    """DR error per dive against its UKF semi-major axis (the 3-sigma bound along track) and
    against the distance flown, with the paper's 0.5 km per 2 km."""
    import matplotlib.pyplot as plt

    df = _dives(replay_df)
    err, axis = df["dr_error_m"].to_numpy(float), df["dr_ukf_semi_major_m"].to_numpy(float)
    dist_km = df["onboard_speed_mps"].to_numpy(float) * df["underwater_s"].to_numpy(float) / 1000.0
    off = ~df["current_correction"].astype("boolean").fillna(True).to_numpy(bool)
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.6))
    for mask, label, marker in ((~off, "correction on", "o"), (off, "correction off", "s")):
        ok = mask & np.isfinite(err) & np.isfinite(axis)
        a.scatter(axis[ok], err[ok], s=14, marker=marker, label=f"{label} (n={ok.sum()})", alpha=0.7)
        ok = mask & np.isfinite(err) & np.isfinite(dist_km)
        b.scatter(dist_km[ok], err[ok], s=14, marker=marker, label=label, alpha=0.7)
    lim = np.nanmax(np.r_[axis[np.isfinite(axis)], 1.0])
    a.plot([0, lim], [0, lim], "k--", lw=0.8, label="DR error = 3-sigma semi-major")
    a.set_xlabel("UKF 3-sigma semi-major axis (m)")
    a.set_ylabel("DR error |fix - DR| (m)")
    top = np.nanmax(np.r_[dist_km[np.isfinite(dist_km)], 2.0])
    b.plot([0, top], [0, 250.0 * top], "r-", lw=0.8, label="paper: 0.5 km per 2 km")
    b.set_xlabel("distance flown through water (km)")
    for ax in (a, b):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("Dead-reckoning error of the real dives against the UKF bound", fontsize=10)
    fig.tight_layout()
    return fig


__all__ = ["DR_ERROR", "FIRMWARE", "dr_error_figure", "dr_error_rows", "firmware_rows", "markdown"]
