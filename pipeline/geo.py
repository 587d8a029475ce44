"""Geodesy on the WGS84 ellipsoid (pyproj ``Geod``), vectorised over arrays.

Conventions: latitude/longitude in decimal degrees, bearings clockwise from true north in
degrees [0, 360), distances in metres, local offsets as (east_m, north_m).
"""

from __future__ import annotations

import numpy as np
from pyproj import Geod

WGS84 = Geod(ellps="WGS84")

#: Slocum's "no value" marker in raw sensor data.
SLOCUM_NO_VALUE = 69696969.0


def _arrays(*xs):
    return np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in xs))


def inverse(lat1, lon1, lat2, lon2) -> tuple[np.ndarray, np.ndarray]:
    """Range (m) and initial bearing (deg, [0, 360)) from point 1 to point 2."""
    lat1, lon1, lat2, lon2 = _arrays(lat1, lon1, lat2, lon2)
    az, _, dist = WGS84.inv(lon1, lat1, lon2, lat2)
    return np.asarray(dist, float), np.mod(np.asarray(az, float), 360.0)


def forward(lat, lon, bearing_deg, range_m) -> tuple[np.ndarray, np.ndarray]:
    """Point reached from (lat, lon) after ``range_m`` metres along ``bearing_deg``."""
    lat, lon, bearing_deg, range_m = _arrays(lat, lon, bearing_deg, range_m)
    lon2, lat2, _ = WGS84.fwd(lon, lat, bearing_deg, range_m)
    return np.asarray(lat2, float), np.asarray(lon2, float)


def enu(lat0, lon0, lat, lon) -> tuple[np.ndarray, np.ndarray]:
    """Offsets (east_m, north_m) of (lat, lon) from the origin (lat0, lon0).

    Azimuthal-equidistant: the geodesic distance and initial bearing from the origin, so that
    ``offset(lat0, lon0, *enu(lat0, lon0, lat, lon))`` returns (lat, lon) exactly.
    """
    dist, az = inverse(lat0, lon0, lat, lon)
    rad = np.deg2rad(az)
    return dist * np.sin(rad), dist * np.cos(rad)


def offset(lat0, lon0, east_m, north_m) -> tuple[np.ndarray, np.ndarray]:
    """Point at the azimuthal-equidistant offset (east_m, north_m) from (lat0, lon0)."""
    east_m, north_m = _arrays(east_m, north_m)
    dist = np.hypot(east_m, north_m)
    az = np.rad2deg(np.arctan2(east_m, north_m))
    return forward(lat0, lon0, az, dist)


def wrap180(deg) -> np.ndarray:
    """Wrap angles (deg) to [-180, 180)."""
    return np.mod(np.asarray(deg, dtype=float) + 180.0, 360.0) - 180.0


def nmea_to_decimal(ddmm) -> np.ndarray:
    """NMEA DDMM.MMMM (sign carries the hemisphere) to decimal degrees.

    Slocum's 69696969 "no value" and non-finite inputs become NaN.
    """
    x = np.asarray(ddmm, dtype=float)
    flat = np.atleast_1d(x).ravel()
    out = np.full(flat.shape, np.nan)
    ok = np.isfinite(flat) & (np.abs(flat) != SLOCUM_NO_VALUE) & (np.abs(flat) < 18100.0)
    a = np.abs(flat[ok])
    deg = np.floor(a / 100.0)
    minutes = a - 100.0 * deg
    good = minutes < 60.0
    idx = np.flatnonzero(ok)[good]
    out[idx] = np.sign(flat[idx]) * (deg[good] + minutes[good] / 60.0)
    out = out.reshape(x.shape)
    return out if out.ndim else out[()]


def decimal_to_nmea(deg, decimals: int = 4) -> np.ndarray:
    """Decimal degrees to NMEA DDMM.MMMM (sign carries the hemisphere), the minutes rounded to
    ``decimals`` places with the carry into the degrees (never 60.0 minutes). Inverse of
    :func:`nmea_to_decimal` up to that rounding."""
    x = np.asarray(deg, dtype=float)
    a = np.abs(x)
    whole = np.floor(a)
    minutes = np.round((a - whole) * 60.0, decimals)
    carry = minutes >= 60.0
    whole = np.where(carry, whole + 1.0, whole)
    minutes = np.where(carry, minutes - 60.0, minutes)
    out = np.sign(x) * (100.0 * whole + minutes)
    return out if out.ndim else out[()]
