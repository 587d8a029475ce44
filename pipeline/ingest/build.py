"""Surfacings and segments of one mission from Slocum records (vectorised), and segments from
surfacings of any source. The conventions are in ``docs/ingest.md``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from pipeline.geo import SLOCUM_NO_VALUE, inverse, nmea_to_decimal
from pipeline.ingest import firmware as fw
from pipeline.ingest.firmware import depth_series
from pipeline.ingest.dives import MAX_SPEED_MPS, dive_columns
from pipeline.ingest.files import glider_of
from pipeline.ingest.reasons import binary_reasons
from pipeline.ingest.files import utc_from_s as _utc
from pipeline.ingest.frames import frame, text
from pipeline.schema import SEGMENTS, SENSORS, SURFACINGS


@dataclass(frozen=True)
class SurfacingRules:
    """How GPS fixes are grouped into surfacings.

    Two consecutive good fixes belong to different surfacings when the glider dived between
    them: ``m_depth`` reached ``dive_depth_m`` and at least ``min_dive_s`` passed, or, with no
    depth recorded between them, more than ``max_surface_gap_s`` passed.
    """

    dive_depth_m: float = 3.0
    min_dive_s: float = 300.0
    max_surface_gap_s: float = 1800.0
    #: an m_water_vx published up to this long before the first fix still belongs to the surfacing
    water_v_lead_s: float = 120.0


def _iso(seconds: float) -> str:
    """s since 1970 -> ISO 8601 UTC, or the number itself when it is not a representable time."""
    t = _utc(np.array([seconds]))[0]
    return f"{seconds!r} s" if pd.isna(t) else t.isoformat()




def _at(s: fw.Sensors, name: str, t: np.ndarray, f: np.ndarray) -> np.ndarray:
    """The sensor's value in the same record (same time and file) as each (t, f); NaN if none."""
    ts, vs, fs = s.get(name, fw.EMPTY)
    out = np.full(len(t), np.nan)
    if len(ts) == 0:
        return out
    j = np.searchsorted(ts, t)
    for step in (0, 1):  # the same time may come from two files (sbd + dbd of one segment)
        jj = np.clip(j + step, 0, len(ts) - 1)
        hit = np.isnan(out) & (ts[jj] == t) & (fs[jj] == f)
        out[hit] = vs[jj][hit]
    return out


def good_fixes(s: fw.Sensors) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Split the m_gps_lat updates of one mission into good fixes and rejected ones.

    A good fix has m_gps_lon in the same record, neither is 69696969, the DDMM converts to a
    position on Earth (not 0 N 0 E), m_gps_status is 0 when logged in that record (else
    m_gps_full_status, when logged, is 0: it also cycles through 7 during good fixes), and no other file already gave a fix at the same time (sbd + dbd of one
    segment). Returns (fixes: time_s, lat_deg, lon_deg, file; rejects: time_s, file, reason).
    """
    t, lat_raw, f = s.get("m_gps_lat", fw.EMPTY)
    lon_raw = _at(s, "m_gps_lon", t, f)
    lat, lon = nmea_to_decimal(lat_raw), nmea_to_decimal(lon_raw)
    status, full = _at(s, "m_gps_status", t, f), _at(s, "m_gps_full_status", t, f)
    reason = np.full(len(t), "", dtype=object)
    checks = (
        (~np.isfinite(lat_raw) | ~np.isfinite(lon_raw), "m_gps_lat without m_gps_lon in the same record"),
        ((np.abs(lat_raw) == SLOCUM_NO_VALUE) | (np.abs(lon_raw) == SLOCUM_NO_VALUE), "no-value marker 69696969"),
        (~np.isfinite(lat) | ~np.isfinite(lon) | (np.abs(lat) > 90) | (np.abs(lon) > 180), "not a DDMM position on Earth"),
        ((lat == 0) & (lon == 0), "0 N 0 E (receiver default)"),
        (np.isfinite(status) & (status != 0), "m_gps_status not 0 (no valid fix)"),
        (~np.isfinite(status) & np.isfinite(full) & (full != 0), "m_gps_full_status not 0 (no valid fix)"),
    )
    for bad, why in checks:
        reason = np.where((reason == "") & bad, why, reason)
    good = reason == ""
    tg = np.round(t * 1000.0)
    dup = np.zeros(len(t), bool)
    gi = np.flatnonzero(good)
    dup[gi[1:]] = np.diff(tg[gi]) == 0
    reason = np.where(dup, "same fix already read from another file of the segment", reason)
    good &= ~dup
    fixes = pd.DataFrame({"time_s": t[good], "lat_deg": lat[good], "lon_deg": lon[good], "file": f[good]})
    rejects = pd.DataFrame({"time_s": t[~good], "file": f[~good], "reason": reason[~good]})
    return fixes, rejects


def label_surfacings(fix_t: np.ndarray, depth_t: np.ndarray, depth_m: np.ndarray, rules: SurfacingRules) -> np.ndarray:
    """0-based surfacing label of every fix (fix_t sorted): a new surfacing starts after a dive."""
    if len(fix_t) == 0:
        return np.empty(0, dtype=np.int64)
    idx = np.searchsorted(depth_t, fix_t)
    count = np.diff(idx)
    maxd = np.full(len(fix_t) - 1, -np.inf)
    d = depth_m[:idx[-1]]  # depths after the last fix belong to no interval between fixes
    if len(d):
        red = np.maximum.reduceat(d, np.clip(idx[:-1], 0, len(d) - 1))
        maxd = np.where(count > 0, red, -np.inf)
    gap = np.diff(fix_t)
    dived = ((maxd >= rules.dive_depth_m) & (gap >= rules.min_dive_s)) | ((count == 0) & (gap > rules.max_surface_gap_s))
    return np.concatenate([[0], np.cumsum(dived)])


def binary_surfacings(s: fw.Sensors, files: list[str], deployment: str, mission: str,
                      rules: SurfacingRules = SurfacingRules()) -> tuple[pd.DataFrame, pd.DataFrame, list[dict]]:
    """Surfacings of one mission from its Slocum sensor series.

    Returns (surfacings [SURFACINGS columns], sensors [m_water_vx/vy updates, SENSORS columns],
    rejected fixes as reject dicts).
    """
    fixes, bad = good_fixes(s)
    rejects = [{"mission": mission, "source_file": files[f], "position": f"time {_iso(t)}", "kind": "fix", "reason": why}
               for t, f, why in zip(bad["time_s"], bad["file"], bad["reason"])]
    dt, dm = depth_series(s)
    ft = fixes["time_s"].to_numpy()
    lab = label_surfacings(ft, dt, dm, rules)
    n = int(lab[-1]) + 1 if len(lab) else 0
    first = np.searchsorted(lab, np.arange(n), side="left")
    last = np.searchsorted(lab, np.arange(n), side="right") - 1
    t_first, t_last = ft[first], ft[last]
    t_next = np.append(t_first[1:], np.inf)
    deep_t = dt[dm >= rules.dive_depth_m]
    j = np.searchsorted(deep_t, t_last, side="right")
    cand = deep_t[np.clip(j, 0, len(deep_t) - 1)] if len(deep_t) else np.full(n, np.inf)
    dive_start = np.where((j < len(deep_t)) & (cand < t_next), cand, t_last)
    prev_last = np.concatenate([[-np.inf], t_last[:-1]])
    lat_f, lon_f = fixes["lat_deg"].to_numpy(), fixes["lon_deg"].to_numpy()
    wlat = nmea_to_decimal(fw.setting_at(s, "c_wpt_lat", dive_start))
    wlon = nmea_to_decimal(fw.setting_at(s, "c_wpt_lon", dive_start))
    unset = (wlat == 0.0) & (wlon == 0.0)  # c_wpt_* 0/0: no waypoint set
    wlat, wlon = np.where(unset, np.nan, wlat), np.where(unset, np.nan, wlon)
    # DR position on arrival: the last m_lat/m_lon before the first fix (the fix record resets it)
    before = t_first - fw.SAME_RECORD_S
    dr_lat = nmea_to_decimal(fw.held(*fw.valid(s, "m_lat")[:2], before, prev_last))
    dr_lon = nmea_to_decimal(fw.held(*fw.valid(s, "m_lon")[:2], before, prev_last))
    cur = fw.current_in_force(s, t_first, dive_start, rules.water_v_lead_s)
    corr = fw.setting_at(s, "u_use_current_correction", dive_start)
    speed = fw.setting_at(s, "m_avg_speed", dive_start)
    speed = np.where((speed > 0) & (speed < MAX_SPEED_MPS), speed, np.nan)
    reason, reason_src = binary_reasons(n, *fw.valid(s, "x_hit_a_waypoint")[:2], t_last[:-1], t_first[1:])
    surf = frame(SURFACINGS, {
        "deployment": deployment, "glider": glider_of(mission), "mission": mission,
        "surfacing_id": np.arange(n, dtype=np.int32),
        "time_utc": _utc(t_first), "gps_lat_deg": lat_f[first], "gps_lon_deg": lon_f[first],
        "last_fix_time_utc": _utc(t_last), "last_fix_lat_deg": lat_f[last], "last_fix_lon_deg": lon_f[last],
        "n_fixes": (last - first + 1).astype(np.int32),
        "dr_lat_deg": dr_lat, "dr_lon_deg": dr_lon, "dr_error_m": dr_error_m(lat_f[first], lon_f[first], dr_lat, dr_lon),
        "wpt_lat_deg": wlat, "wpt_lon_deg": wlon, "wpt_range_m": np.full(n, np.nan), "wpt_bearing_deg": np.full(n, np.nan),
        "water_vx_mps": cur["water_vx_mps"], "water_vy_mps": cur["water_vy_mps"],
        "water_v_source": cur["water_v_source"],
        "first_fix_water_vx_mps": cur["first_fix_water_vx_mps"], "first_fix_water_vy_mps": cur["first_fix_water_vy_mps"],
        "current_correction": pd.array(np.where(np.isfinite(corr), corr != 0, None), dtype="boolean"),
        "current_correction_source": np.where(np.isfinite(corr), "binary", "none"),
        "avg_speed_mps": speed, "avg_speed_source": np.where(np.isfinite(speed), "binary", "none"),
        "surface_reason": reason, "surface_reason_source": reason_src,
        "because": "", "source_kind": "slocum",
        "source_file": text(files, fixes["file"].to_numpy()[first]) if n else np.zeros(0, object),
    }, n)
    w0, w1 = fw.stay_windows(t_first, rules.water_v_lead_s)
    return surf, _water_v_sensors(s, files, deployment, mission, w0, w1), rejects


def dr_error_m(lat_deg: np.ndarray, lon_deg: np.ndarray, dr_lat_deg: np.ndarray, dr_lon_deg: np.ndarray) -> np.ndarray:
    """Geodesic distance (m) from each first fix to the DR position; NaN where either is unknown."""
    pts = [np.asarray(x, float) for x in (lat_deg, lon_deg, dr_lat_deg, dr_lon_deg)]
    ok = np.all([np.isfinite(x) for x in pts], axis=0) if len(pts[0]) else np.zeros(0, bool)
    err = np.full(len(ok), np.nan)
    if ok.any():
        err[ok] = np.asarray(inverse(*(x[ok] for x in pts))[0], float).reshape(-1)
    return err


def finish_surfacings(surf: pd.DataFrame) -> pd.DataFrame:
    """Columns derived from the others: ``dr_error_m`` (:func:`dr_error_m`), on a copy."""
    return surf.assign(dr_error_m=dr_error_m(*(surf[c].to_numpy(float) for c in
                                               ("gps_lat_deg", "gps_lon_deg", "dr_lat_deg", "dr_lon_deg"))))


def _water_v_sensors(s: fw.Sensors, files, deployment, mission, window_start, window_end) -> pd.DataFrame:
    """Every m_water_vx / m_water_vy update as SENSORS rows; surfacing_id is the surfacing whose
    stay window (first fix - lead .. next first fix - lead) holds it, else -1; line is 0."""
    t, v, f, sid, name = [], [], [], [], []
    for i, sensor in enumerate(("m_water_vx", "m_water_vy")):
        ts, vs, fs = fw.valid(s, sensor)
        k = np.searchsorted(window_start, ts, side="right") - 1
        inside = (k >= 0) & (ts < window_end[np.clip(k, 0, None)]) if len(window_end) else np.zeros(len(ts), bool)
        t.append(ts), v.append(vs), f.append(fs), sid.append(np.where(inside, k, -1)), name.append(np.full(len(ts), i))
    t, v, f, sid, name = (np.concatenate(x) for x in (t, v, f, sid, name))
    n = len(t)
    return frame(SENSORS, {
        "deployment": deployment, "glider": glider_of(mission), "mission": mission,
        "surfacing_id": sid.astype(np.int32), "source_file": text(files, f) if n else np.zeros(0, object),
        "line": np.zeros(n, np.int32), "sensor": text(["m_water_vx", "m_water_vy"], name), "units": "m/s",
        "value": v, "age_s": np.zeros(n), "time_utc": _utc(t)}, n)


def segments(surf: pd.DataFrame, sensors: fw.Sensors | None = None, rules: SurfacingRules = SurfacingRules()) -> pd.DataFrame:
    """Segments of one mission from its time-ordered surfacings (segment i: surfacing i -> i+1);
    measured max depth / pitch / heading / speed from the Slocum sensor series when given.

    The current in force, the switch and the speed are the start surfacing's (ingest resolved
    them, carried values included); whether the segment is a dive, the fallback speed and the
    realised current come from :func:`pipeline.ingest.dives.dive_columns`.
    """
    s = surf.reset_index(drop=True)
    n = max(len(s) - 1, 0)
    a, b = s.iloc[:n], s.iloc[1:n + 1]
    t0 = pd.DatetimeIndex(a["last_fix_time_utc"]).asi8 / 1e9
    t1 = pd.DatetimeIndex(b["time_utc"]).asi8 / 1e9
    rng, _ = inverse(a["last_fix_lat_deg"], a["last_fix_lon_deg"], a["wpt_lat_deg"], a["wpt_lon_deg"])
    realised = fw.published_current(b)
    cols = {
        "deployment": a["deployment"].to_numpy(), "glider": a["glider"].to_numpy(), "mission": a["mission"].to_numpy(),
        "segment_id": np.arange(n, dtype=np.int32),
        "start_surfacing_id": a["surfacing_id"].to_numpy(np.int32), "end_surfacing_id": b["surfacing_id"].to_numpy(np.int32),
        "start_time_utc": a["last_fix_time_utc"].to_numpy(), "end_time_utc": b["time_utc"].to_numpy(),
        "start_lat_deg": a["last_fix_lat_deg"].to_numpy(), "start_lon_deg": a["last_fix_lon_deg"].to_numpy(),
        "wpt_lat_deg": a["wpt_lat_deg"].to_numpy(), "wpt_lon_deg": a["wpt_lon_deg"].to_numpy(),
        "end_lat_deg": b["gps_lat_deg"].to_numpy(), "end_lon_deg": b["gps_lon_deg"].to_numpy(),
        "water_vx_mps": a["water_vx_mps"].to_numpy(float), "water_vy_mps": a["water_vy_mps"].to_numpy(float),
        "water_v_source": a["water_v_source"].to_numpy(object),
        "realised_water_vx_mps": realised[0], "realised_water_vy_mps": realised[1],
        "current_correction": a["current_correction"].array,
        "current_correction_source": a["current_correction_source"].to_numpy(object),
        "end_dr_lat_deg": b["dr_lat_deg"].to_numpy(float), "end_dr_lon_deg": b["dr_lon_deg"].to_numpy(float),
        "dr_error_m": b["dr_error_m"].to_numpy(float),
        "surface_reason": b["surface_reason"].to_numpy(object),
        "duration_s": t1 - t0,
        "range_wpt_m": np.asarray(rng, float).reshape(-1)[:n],
        **_measured(sensors, t0, t1),
    }
    cols.update(dive_columns(cols, a["avg_speed_mps"].to_numpy(float), a["avg_speed_source"].to_numpy(object),
                             sensors, t0, t1, rules.dive_depth_m))
    return frame(SEGMENTS, cols, n)


def _per_segment(t: np.ndarray, s0: np.ndarray, s1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Segment index of each time (s0 sorted) and whether it lies inside that segment."""
    k = np.searchsorted(s0, t, side="right") - 1
    return k, (k >= 0) & (t < s1[np.clip(k, 0, None)])


def _measured(s: fw.Sensors | None, s0: np.ndarray, s1: np.ndarray) -> dict[str, np.ndarray]:
    """Per-segment measured summaries over updates with s0 < time < s1 (s since 1970, vectorised)."""
    n = len(s0)
    out = {k: np.full(n, np.nan) for k in ("max_depth_m", "pitch_dive_deg", "pitch_climb_deg", "heading_deg", "speed_mps")}
    if s is None or n == 0:
        return out

    t, d = depth_series(s)
    k, v = _inside(t, d, s0, s1)
    np.fmax.at(out["max_depth_m"], k, v)
    t, p, _ = fw.valid(s, "m_pitch")
    p = np.rad2deg(p)
    for key, sel in (("pitch_dive_deg", p < -5.0), ("pitch_climb_deg", p > 5.0)):
        out[key] = _median(*_inside(t[sel], p[sel], s0, s1), n)
    t, h, _ = fw.valid(s, "m_heading")
    k, h = _inside(t, h, s0, s1)
    out["heading_deg"] = np.mod(np.rad2deg(np.arctan2(_mean(k, np.sin(h), n), _mean(k, np.cos(h), n))), 360.0)
    out["speed_mps"] = _mean(*_inside(*fw.valid(s, "m_speed")[:2], s0, s1), n)
    return out


def _inside(t: np.ndarray, v: np.ndarray, s0: np.ndarray, s1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(segment index, value) of the updates inside a segment."""
    k, inside = _per_segment(t, s0, s1)
    return k[inside], v[inside]


def _mean(k: np.ndarray, v: np.ndarray, n: int) -> np.ndarray:
    """Mean of ``v`` per segment index ``k`` (NaN for a segment without values)."""
    count = np.bincount(k, minlength=n)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, np.bincount(k, weights=v, minlength=n) / count, np.nan)


def _median(k: np.ndarray, v: np.ndarray, n: int) -> np.ndarray:
    """Median of ``v`` per segment index ``k`` (the mean of the two middle values of an even
    count; NaN for a segment without values)."""
    order = np.lexsort((v, k))
    ks, vs = k[order], v[order]
    lo, hi = np.searchsorted(ks, np.arange(n), "left"), np.searchsorted(ks, np.arange(n), "right")
    count = hi - lo
    has = count > 0
    out = np.full(n, np.nan)
    out[has] = 0.5 * (vs[(lo + (count - 1) // 2)[has]] + vs[(lo + count // 2)[has]])
    return out


def order_surfacings(surf: pd.DataFrame) -> pd.DataFrame:
    """Time-order surfacings and renumber surfacing_id 0.. (SURFACINGS columns)."""
    order = np.argsort(surf["time_utc"].to_numpy(), kind="stable")
    if (np.diff(order) != 1).any():  # most missions' surfacings come in time order already
        surf = surf.iloc[order]
    return frame(SURFACINGS, {**surf, "surfacing_id": np.arange(len(surf), dtype=np.int32)}, len(surf))
