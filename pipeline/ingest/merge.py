"""Binary and Dockserver-dialog surfacings of one mission made one: the dialogs of one surface
stay folded together, and dialogs that coincide with a binary surfacing merged into it
(``docs/ingest.md``, "Dockserver logs")."""

from __future__ import annotations

import numpy as np
import pandas as pd

from pipeline.ingest.dockserver import SAME_FIX_S

#: a dialog surfacing within this of a binary surfacing's fixes is the same surfacing
MERGE_S = 600.0


def _secs(times: pd.Series) -> np.ndarray:
    """UTC timestamps -> s since 1970."""
    return pd.DatetimeIndex(pd.to_datetime(times, utc=True)).asi8 / 1e9


def merge_stays(dialogs: pd.DataFrame, min_dive_s: float) -> tuple[pd.DataFrame, list[dict], pd.DataFrame]:
    """Dialog surfacings of one mission (from any number of logs) closer than ``min_dive_s`` are
    one surface stay (a glider that calls twice): first fix, last fix (L), the first reason, the
    last waypoint and current printed. Returns (stays, rejects for the folded rows, key map
    (_src, _key) -> (_src_to, _key_to))."""
    d = dialogs.sort_values(["glider", "time_utc"], kind="stable").reset_index(drop=True)
    t0, t1 = _secs(d["time_utc"]), _secs(d["last_fix_time_utc"])
    same_glider = d["glider"].eq(d["glider"].shift()).to_numpy()
    prev_last = np.concatenate([[-np.inf], t1[:-1]])
    label = np.cumsum(~same_glider | (t0 - prev_last >= min_dive_s))
    repeat = same_glider & (np.abs(t0 - np.concatenate([[np.inf], t0[:-1]])) <= SAME_FIX_S) \
        & (label == np.concatenate([[-1], label[:-1]]))
    g = d.groupby(label, sort=False)
    first, last = g.head(1).index.to_numpy(), g.tail(1).index.to_numpy()
    out = d.loc[first].reset_index(drop=True)
    for col in ("last_fix_time_utc", "last_fix_lat_deg", "last_fix_lon_deg"):
        out[col] = d.loc[last, col].to_numpy()
    out["n_fixes"] = (g["n_fixes"].sum() - pd.Series(repeat).groupby(label, sort=False).sum()).to_numpy(np.int32)
    out["because"] = d["because"].replace("", np.nan).groupby(label, sort=False).first().fillna("").to_numpy()
    told = d["surface_reason"].where(d["surface_reason_source"] == "dialog")
    out["surface_reason"] = told.groupby(label, sort=False).first().reindex(np.unique(label)).fillna("unknown").to_numpy()
    out["surface_reason_source"] = np.where(out["surface_reason"] == "unknown", "none", "dialog")
    with_wpt = d[d["wpt_lat_deg"].notna()].groupby(label[d["wpt_lat_deg"].notna().to_numpy()], sort=False).tail(1)
    at = pd.Series(np.searchsorted(np.unique(label), label[with_wpt.index]), dtype=np.int64)
    for col in ("wpt_lat_deg", "wpt_lon_deg", "wpt_range_m", "wpt_bearing_deg"):
        out.loc[at.to_numpy(), col] = with_wpt[col].to_numpy()
    for col in _LAST_PRINTED:  # what the last dialog of the stay printed
        out[col] = d[col].where(d[col].notna()).groupby(label, sort=False).last().reindex(np.unique(label)).to_numpy()
    out["water_v_source"] = np.where(out["water_vx_mps"].notna() & out["water_vy_mps"].notna(), "dialog", "none")
    out["current_correction"] = out["current_correction"].astype("boolean")
    folded = np.setdiff1d(np.arange(len(d)), first)
    rep = d.loc[first].set_index(label[first])
    rejects = [{"mission": d.at[i, "mission"], "source_file": d.at[i, "source_file"],
                "position": f"time {d.at[i, 'time_utc'].isoformat()}", "kind": "surfacing",
                "reason": ("repeat of the fix" if repeat[i] else "another fix of the surface stay")
                + f" at {rep.at[label[i], 'time_utc'].isoformat()} (merged into it)"} for i in folded]
    keymap = pd.DataFrame({"_src": d.loc[folded, "_src"].to_numpy(), "_key": d.loc[folded, "_key"].to_numpy(),
                           "_src_to": rep.loc[label[folded], "_src"].to_numpy(),
                           "_key_to": rep.loc[label[folded], "_key"].to_numpy()})
    return out, rejects, keymap


def merge_dialogs(binary: pd.DataFrame, dialog: pd.DataFrame) -> tuple[pd.DataFrame, list[dict], dict[int, int]]:
    """Dialog surfacings that coincide with binary ones enrich them (because, waypoint range and
    bearing, missing values); the others are kept as their own rows. Returns (surfacings, rejects
    for merged dialogs, dialog row -> binary row it merged into)."""
    if binary.empty or dialog.empty:
        return pd.concat([x for x in (binary, dialog) if not x.empty] or [binary], ignore_index=True), [], {}
    b = binary.reset_index(drop=True).copy()
    t0 = _secs(b["time_utc"]) - MERGE_S
    t1 = _secs(b["last_fix_time_utc"]) + MERGE_S
    td = _secs(dialog["time_utc"])
    k = np.searchsorted(t0, td, side="right") - 1
    hit = (k >= 0) & (td <= t1[np.clip(k, 0, None)])
    hit &= dialog["glider"].to_numpy() == b["glider"].to_numpy()[np.clip(k, 0, None)]
    merged: dict[int, int] = {}
    rejects = []
    for i in np.flatnonzero(hit):
        j, d = int(k[i]), dialog.iloc[i]
        for cols, source in _FILLED_BY_DIALOG:
            if _missing(b.at[j, cols[0]]) and not _missing(d[cols[0]]):
                for col in cols:
                    b.at[j, col] = d[col]
                if source:
                    b.at[j, source] = d[source]
        if d["surface_reason_source"] == "dialog":  # the firmware's own word beats what the binaries suggest
            b.at[j, "surface_reason"], b.at[j, "surface_reason_source"] = d["surface_reason"], "dialog"
        merged[i] = j
        rejects.append({"mission": d["mission"], "source_file": d["source_file"], "position": f"time {d['time_utc'].isoformat()}",
                        "kind": "surfacing", "reason": f"same surfacing as the binary one at {b.at[j, 'time_utc'].isoformat()} (merged into it)"})
    rest = dialog.iloc[np.flatnonzero(~hit)]
    return pd.concat([b, rest], ignore_index=True), rejects, merged


#: dialog columns a merged stay takes from the last dialog that printed them
_LAST_PRINTED = ("water_vx_mps", "water_vy_mps", "current_correction", "current_correction_source", "avg_speed_mps",
                 "avg_speed_source")
#: (columns, their source column) a dialog fills in a binary surfacing that lacks them
_FILLED_BY_DIALOG = (
    (("because",), ""), (("dr_lat_deg", "dr_lon_deg"), ""), (("wpt_range_m", "wpt_bearing_deg"), ""),
    (("wpt_lat_deg", "wpt_lon_deg"), ""), (("water_vx_mps", "water_vy_mps"), "water_v_source"),
    (("current_correction",), "current_correction_source"), (("avg_speed_mps",), "avg_speed_source"),
)


def _missing(value) -> bool:
    """An empty string, NaN or null: nothing known."""
    if isinstance(value, str):
        return not value
    return value is None or value is pd.NA or (isinstance(value, float) and not np.isfinite(value))


__all__ = ["MERGE_S", "merge_dialogs", "merge_stays"]
