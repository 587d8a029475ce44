"""Error models of the virtual glider: GPS fixes, the dead-reckoning error, fix resolution.

The dead-reckoning error is the displacement the glider does not know about after a dive of
duration T, drawn from the UKF noise model (:class:`pipeline.config.UkfNoise`): a body-velocity
random walk of spectral density q (m^2/s^3) integrated twice gives a position error of variance
q T^3 / 3 along each body axis (the lateral axis with ``q_v[1]``; the forward axis with ``q_v[0]``
unless the depth sensor observes the forward speed, ``pressure=True``), plus the white heading
noise of the compass averaged at its rate: (U sigma_h)^2 T / f across the track. For a 2 km dive
at 0.2083 m/s the lateral 3-sigma is 582 m, the paper's baseline semi-major axis.
"""

from __future__ import annotations

import numpy as np

from pipeline import geo
from pipeline.config import UkfNoise

#: decimals of the minutes in the dialog's "GPS Location:" (DDMM.MMM) and the .ma waypoints
FIX_DECIMALS = 3
WAYPOINT_DECIMALS = 4


def quantize_deg(deg, decimals: int) -> np.ndarray:
    """Decimal degrees rounded as they are printed in DDMM with ``decimals`` minute decimals."""
    return geo.nmea_to_decimal(geo.decimal_to_nmea(deg, decimals))


def gps_fix(true_lat_deg, true_lon_deg, z_east, z_north, sigma_m) -> tuple[np.ndarray, np.ndarray]:
    """A GPS fix: the true position plus Gaussian noise (``z_*`` standard normal draws, ``sigma_m``
    1-sigma per axis, m), rounded to the dialog's DDMM.MMM resolution."""
    lat, lon = geo.offset(true_lat_deg, true_lon_deg, np.asarray(z_east) * sigma_m, np.asarray(z_north) * sigma_m)
    return quantize_deg(lat, FIX_DECIMALS), quantize_deg(lon, FIX_DECIMALS)


def dr_error_sigma_m(duration_s, speed_mps, noise: UkfNoise, *, pressure=True) -> tuple[np.ndarray, np.ndarray]:
    """1-sigma dead-reckoning error (forward_m, lateral_m) after a dive of ``duration_s`` seconds.

    Parameters
    ----------
    duration_s : array_like
        Time underwater (s).
    speed_mps : array_like
        Horizontal through-water speed U (m/s).
    noise : UkfNoise
        q_v_mps2_per_s (body x, y), heading_rms_deg and attitude_rate_hz are used.
    pressure : bool or array_like of bool
        The depth sensor observes the forward speed (no forward random-walk error).

    Returns
    -------
    (forward_m, lateral_m) : tuple of numpy.ndarray
    """
    t = np.asarray(duration_s, dtype=float)
    qx, qy, _ = noise.q_v_mps2_per_s
    heading_var = (np.asarray(speed_mps, float) * np.deg2rad(noise.heading_rms_deg)) ** 2 * t / noise.attitude_rate_hz
    lateral = np.sqrt(qy * t**3 / 3.0 + heading_var)
    forward = np.where(pressure, 0.0, np.sqrt(qx * t**3 / 3.0))
    return np.broadcast_to(forward, lateral.shape).copy(), lateral


def dr_error_enu_m(heading_deg, forward_m, lateral_m) -> tuple[np.ndarray, np.ndarray]:
    """Body-axis displacement (forward, starboard) of a glider on ``heading_deg`` as (east_m, north_m)."""
    h = np.deg2rad(np.asarray(heading_deg, float))
    f, s = np.asarray(forward_m, float), np.asarray(lateral_m, float)
    return f * np.sin(h) + s * np.cos(h), f * np.cos(h) - s * np.sin(h)
