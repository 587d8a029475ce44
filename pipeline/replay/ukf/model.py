"""The dead-reckoning model of the UKF (paper section "Dead reckoning error estimation").

State (error-state form, 9 values): ``x = [p (3), dtheta (3), v (3)]``

* ``p``: position (m) in the *track frame*: x along the nominal track, y to starboard, z down.
  The covariance is invariant to the track's heading (rotation about the vertical), so the
  filter always flies heading 0 and callers rotate the ellipse by the track bearing.
* ``dtheta``: attitude error as a rotation vector (rad) in world axes; the attitude is
  ``q = exp(dtheta) (x) q_ref`` with the unit reference quaternion ``q_ref`` kept *outside* the
  sigma points (Hamilton, scalar first, body-to-world). After every update the estimated
  ``dtheta`` is folded into ``q_ref`` and reset to zero.
* ``v``: body-frame velocity (m/s): x forward, y starboard, z down in body axes.

Continuous dynamics (paper eqs. 3-5): ``p' = C(q) v``, ``q' = 1/2 Omega(eta_q) q``,
``v' = eta_v``. The deterministic parts of ``q'`` and ``v'`` are zero, so q and v are constant
over a step and RK4 of eq. 3 equals ``p + dt C(q) v`` exactly. The commanded pitch reversals of
the sawtooth are known inputs: at each inflection ``q_ref <- q_ref (x) q_y(+-2 pitch)`` (a body
y rotation); in world-axis error coordinates this leaves ``dtheta`` and its covariance unchanged.

Measurements: attitude (heading, pitch, roll; ZYX Euler angles of ``q``) every step at
``attitude_rate_hz``; depth ``p_z`` at ``pressure_rate_hz``.

Every function here is numba-compiled so the fast filter and the filterpy reference share one
model; they are also callable from Python.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from pipeline.config import UkfNoise
from pipeline.errors import ConfigError

#: state layout
N_X = 9
P_SLICE, A_SLICE, V_SLICE = slice(0, 3), slice(3, 6), slice(6, 9)
#: scaled sigma points (Van der Merwe) with alpha = 1, beta = 2, kappa = 0: 2n + 1 points whose
#: weights are all non-negative (W_m0 = 0, W_c0 = 2, W_i = 1/(2n)), so no cancellation in the
#: covariance sums even with variances spanning 1e-10 .. 1e5
ALPHA, BETA, KAPPA = 1.0, 2.0, 0.0
LAMBDA = ALPHA**2 * (N_X + KAPPA) - N_X
#: initial position variance (m^2): the start is the GPS fix; the ellipse is the growth of the
#: dead-reckoning error from it (1 mm standard deviation keeps P positive definite)
P0_POSITION_VAR_M2 = 1e-6
#: 3-sigma ellipses
N_SIGMA = 3.0


def weights() -> tuple[np.ndarray, np.ndarray]:
    """Mean and covariance weights of the scaled sigma points (same as filterpy's
    ``MerweScaledSigmaPoints(N_X, ALPHA, BETA, KAPPA)``)."""
    n, lam = N_X, LAMBDA
    wm = np.full(2 * n + 1, 0.5 / (n + lam))
    wc = wm.copy()
    wm[0] = lam / (n + lam)
    wc[0] = lam / (n + lam) + (1.0 - ALPHA**2 + BETA)
    return wm, wc


@dataclass(frozen=True)
class FilterSetup:
    """Everything the filter needs for one straight sawtooth segment (SI units, radians)."""

    dt_s: float
    pressure_every: int          # depth update every this many attitude steps (0: none)
    pitch_rad: float
    speed_mps: float             # horizontal through-water speed U
    max_depth_m: float
    q_att_rad2_per_s: float
    q_v_mps2_per_s: np.ndarray   # (3,) body x, y, z
    r_att_rad2: np.ndarray       # (3,) heading, pitch, roll measurement variances
    r_depth_m2: float
    p0_diag: np.ndarray          # (9,)

    @property
    def body_speed_mps(self) -> float:
        return self.speed_mps / math.cos(self.pitch_rad)

    @property
    def vertical_speed_mps(self) -> float:
        return self.speed_mps * math.tan(self.pitch_rad)

    def q_discrete(self) -> np.ndarray:
        """Discrete process noise of one step: diag(0, Q_q dt, Q_v dt)."""
        q = np.zeros(N_X)
        q[A_SLICE] = self.q_att_rad2_per_s * self.dt_s
        q[V_SLICE] = self.q_v_mps2_per_s * self.dt_s
        return np.diag(q)


def check_geometry(max_depth_m, pitch_deg, speed_mps, where: str = "ukf") -> None:
    """Raise ConfigError unless depth > 0, 0 < pitch < 90 deg and speed > 0 (arrays allowed)."""
    d, p, u = (np.asarray(a, dtype=float) for a in (max_depth_m, pitch_deg, speed_mps))
    if not np.all(np.isfinite(p) & (p > 0.0) & (p < 90.0)):
        raise ConfigError(f"{where}: pitch_deg must be in (0, 90) degrees (a sawtooth needs a dive angle), "
                          f"got {p[~((p > 0) & (p < 90))][:3].tolist() if p.ndim else float(p)!r}")
    if not np.all(np.isfinite(d) & (d > 0.0)):
        raise ConfigError(f"{where}: max_depth_m must be > 0 m, got {d[~(d > 0)][:3].tolist() if d.ndim else float(d)!r}")
    if not np.all(np.isfinite(u) & (u > 0.0)):
        raise ConfigError(f"{where}: speed_mps must be > 0 m/s, got {u[~(u > 0)][:3].tolist() if u.ndim else float(u)!r}")


def setup(noise: UkfNoise, *, max_depth_m: float, pitch_deg: float, speed_mps: float,
          pressure: bool = True) -> FilterSetup:
    """Build the filter setup of one segment geometry from the noise model.

    Raises
    ------
    ConfigError
        Non-positive depth or speed, pitch outside (0, 90) deg, or a pressure rate that is not
        the attitude rate divided by a whole number.
    """
    check_geometry(max_depth_m, pitch_deg, speed_mps)
    ratio = noise.attitude_rate_hz / noise.pressure_rate_hz
    every = int(round(ratio))
    if pressure and (every < 1 or abs(ratio - every) > 1e-9):
        raise ConfigError(f"ukf.attitude_rate_hz / ukf.pressure_rate_hz must be a whole number >= 1, got "
                          f"{noise.attitude_rate_hz} / {noise.pressure_rate_hz}; pick rates such as 5 Hz and 1 Hz")
    rp = math.radians(noise.roll_pitch_rms_deg) ** 2
    hd = math.radians(noise.heading_rms_deg) ** 2
    p0 = np.empty(N_X)
    p0[P_SLICE] = P0_POSITION_VAR_M2
    p0[A_SLICE] = (rp, rp, hd)  # world x (~roll), y (~pitch), z (heading)
    p0[V_SLICE] = max(noise.v0_var_mps2, 1e-30)
    return FilterSetup(
        dt_s=1.0 / noise.attitude_rate_hz, pressure_every=every if pressure else 0,
        pitch_rad=math.radians(pitch_deg), speed_mps=float(speed_mps), max_depth_m=float(max_depth_m),
        q_att_rad2_per_s=noise.q_q_rad2_per_s, q_v_mps2_per_s=np.asarray(noise.q_v_mps2_per_s, dtype=float),
        r_att_rad2=np.array([hd, rp, rp]), r_depth_m2=noise.depth_rms_m**2, p0_diag=p0)


# --------------------------------------------------------------------------- quaternions


@njit(cache=True)
def quat_mul(a, b):
    """Hamilton product a (x) b of quaternions given as 4-sequences (scalar first); a tuple."""
    return (a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
            a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
            a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
            a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0])


@njit(cache=True)
def quat_normalize(q):
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


@njit(cache=True)
def quat_from_rotvec(r0, r1, r2):
    """exp of a rotation vector (rad) as a unit quaternion (tuple)."""
    a2 = r0 * r0 + r1 * r1 + r2 * r2
    if a2 < 1e-4:  # |r| < 0.01 rad: the series below are exact to double precision (next terms < 1e-20)
        c = 1.0 - a2 / 8.0 + a2 * a2 / 384.0 - a2 * a2 * a2 / 46080.0
        s = 0.5 - a2 / 48.0 + a2 * a2 / 3840.0 - a2 * a2 * a2 / 645120.0
        return (c, s * r0, s * r1, s * r2)
    angle = math.sqrt(a2)
    s = math.sin(0.5 * angle) / angle
    return (math.cos(0.5 * angle), s * r0, s * r1, s * r2)


@njit(cache=True)
def quat_pitch(theta):
    """Rotation about the body y axis by theta (rad), nose up positive (tuple)."""
    return (math.cos(0.5 * theta), 0.0, math.sin(0.5 * theta), 0.0)


@njit(cache=True)
def rotate(q, v0, v1, v2):
    """C(q) v: a body-frame vector in world axes, C the body-to-world direction cosine matrix."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    return ((1 - 2 * (y * y + z * z)) * v0 + 2 * (x * y - w * z) * v1 + 2 * (x * z + w * y) * v2,
            2 * (x * y + w * z) * v0 + (1 - 2 * (x * x + z * z)) * v1 + 2 * (y * z - w * x) * v2,
            2 * (x * z - w * y) * v0 + 2 * (y * z + w * x) * v1 + (1 - 2 * (x * x + y * y)) * v2)


@njit(cache=True)
def euler_zyx(q):
    """(heading, pitch, roll) in rad of a unit quaternion, ZYX convention, pitch nose up."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    heading = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    s = min(1.0, max(-1.0, 2 * (w * y - x * z)))
    pitch = math.asin(s)
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    return heading, pitch, roll


@njit(cache=True)
def wrap_pi(a):
    """Wrap an angle (rad) to [-pi, pi)."""
    return (a + math.pi) % (2 * math.pi) - math.pi


@njit(cache=True)
def dives(k, dt_s, vertical_speed_mps, max_depth_m):
    """True when step k (time k dt .. (k+1) dt) of the nominal sawtooth is a dive.

    The commanded pitch of a step is the sawtooth's at the step's midpoint: the glider dives for
    ``max_depth / w`` seconds, climbs as long, and so on (w = U tan pitch).
    """
    half_yos = math.floor((k + 0.5) * dt_s * vertical_speed_mps / max_depth_m)
    return half_yos % 2 == 0


# --------------------------------------------------------------------------- ellipses


def ellipse_axes(pxx, pxy, pyy) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """3-sigma semi-axes (m) and major-axis orientation of horizontal position covariances.

    Parameters
    ----------
    pxx, pxy, pyy : array_like
        Along-track, cross term and cross-track (starboard) variances (m^2).

    Returns
    -------
    semi_major_m, semi_minor_m, orientation_deg
        ``orientation_deg`` is the major axis relative to the track direction, clockwise
        (towards starboard) seen from above, in [0, 180).
    """
    pxx, pxy, pyy = (np.asarray(a, dtype=float) for a in (pxx, pxy, pyy))
    mean = 0.5 * (pxx + pyy)
    rad = np.hypot(0.5 * (pxx - pyy), pxy)
    major = N_SIGMA * np.sqrt(np.maximum(mean + rad, 0.0))
    minor = N_SIGMA * np.sqrt(np.maximum(mean - rad, 0.0))
    orient = np.mod(np.degrees(0.5 * np.arctan2(2.0 * pxy, pxx - pyy)), 180.0)
    return major, minor, orient
