"""The replay's UKF bounds, and the check of the UKF against the glider's real dead reckoning
(``docs/ukf.md``, "Against real dives")."""

from __future__ import annotations

import numpy as np
import pandas as pd

from pipeline import geo
from pipeline.config import ReplayParams
from pipeline.replay.ukf import segment_ellipses

def ukf_ellipses(length_m, heading_deg, depth_m, pitch_deg, speed_mps, params: ReplayParams, prefix: str,
                 keys: tuple[str, ...] = ("semi_major_m", "semi_minor_m", "orientation_deg", "area_m2", "vertical_m")
                 ) -> dict[str, np.ndarray]:
    """UKF 3-sigma bounds (:func:`pipeline.replay.ukf.segment_ellipses`) of straight flights of
    through-water length ``length_m`` along ``heading_deg``, as ``<prefix>_<key>`` columns; the
    orientation turned from track-relative to clockwise from true north, [0, 180). NaN where the
    length is unknown."""
    n = len(length_m)
    out = {f"{prefix}_{k}": np.full(n, np.nan) for k in keys}
    ok = np.isfinite(length_m) & np.isfinite(heading_deg) & (np.asarray(length_m) > 0)
    if ok.any():
        e = segment_ellipses(np.asarray(length_m)[ok], np.asarray(depth_m)[ok], pitch_deg=np.asarray(pitch_deg)[ok],
                             speed_mps=np.asarray(speed_mps)[ok], noise=params.ukf)
        for k in keys:
            out[f"{prefix}_{k}"][ok] = np.asarray(e[k], float)
        o = f"{prefix}_orientation_deg"
        if o in out:
            out[o][ok] = np.mod(out[o][ok] + np.asarray(heading_deg)[ok], 180.0)
    return out


def mahalanobis(err_east_m, err_north_m, semi_major_m, semi_minor_m, orientation_deg) -> np.ndarray:
    """Mahalanobis distance of an error vector in a 3-sigma ellipse's covariance (the semi-axes
    are 3 sigma; the major axis points ``orientation_deg`` clockwise from north)."""
    th = np.radians(orientation_deg)
    along = err_east_m * np.sin(th) + err_north_m * np.cos(th)
    cross = err_east_m * np.cos(th) - err_north_m * np.sin(th)
    return np.hypot(along / (semi_major_m / 3.0), cross / (semi_minor_m / 3.0))


def dr_check(seg: pd.DataFrame, own_speed_mps: np.ndarray, speed_mps: np.ndarray, depth_m: np.ndarray,
             pitch_deg: np.ndarray, params: ReplayParams) -> dict[str, np.ndarray]:
    """The UKF ellipse of each dive as flown, centred on the glider's DR position on arrival,
    and where the end fix lies in it: ``dr_ukf_*``, ``dr_error_mahalanobis``, ``dr_error_in_3sigma``.

    The dive is taken as a straight flight of ``own_speed_mps x underwater_s`` (its through-water
    length) along L -> DR position, filtered at the replay's flight speed ``speed_mps`` (the
    ellipse grows with the length; one speed keeps the UKF to its cached depth nodes). Real DR
    errors also hold what the DR did not know of the current, which the UKF does not model."""
    la, lo = seg["start_lat_deg"].to_numpy(float), seg["start_lon_deg"].to_numpy(float)
    da, do = seg["end_dr_lat_deg"].to_numpy(float), seg["end_dr_lon_deg"].to_numpy(float)
    fa, fo = seg["end_lat_deg"].to_numpy(float), seg["end_lon_deg"].to_numpy(float)
    ok = np.isfinite(la) & np.isfinite(da) & np.isfinite(fa) & seg["is_dive"].to_numpy(bool)
    n = len(seg)
    bearing = np.full(n, np.nan)
    if ok.any():
        bearing[ok] = geo.inverse(la[ok], lo[ok], da[ok], do[ok])[1]
    length = np.where(ok, own_speed_mps * seg["underwater_s"].to_numpy(float), np.nan)
    out = ukf_ellipses(length, bearing, depth_m, pitch_deg, speed_mps, params, prefix="dr_ukf",
                       keys=("semi_major_m", "semi_minor_m", "orientation_deg"))
    d = np.full(n, np.nan)
    good = ok & np.isfinite(out["dr_ukf_semi_major_m"])
    if good.any():
        e, nn = geo.enu(da[good], do[good], fa[good], fo[good])
        d[good] = mahalanobis(e, nn, out["dr_ukf_semi_major_m"][good], out["dr_ukf_semi_minor_m"][good],
                              out["dr_ukf_orientation_deg"][good])
    out["dr_error_mahalanobis"] = d
    out["dr_error_in_3sigma"] = pd.array(np.where(np.isfinite(d), d <= 3.0, None), dtype="boolean")
    return out


__all__ = ["dr_check", "mahalanobis", "ukf_ellipses"]
