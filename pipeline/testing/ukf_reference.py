"""Reference implementation of the dead-reckoning UKF on filterpy's ``UnscentedKalmanFilter``
(filterpy 2.0.0): the oracle of the tests and the baseline of ``bench/ukf.py``.

The model functions (:mod:`pipeline.replay.ukf.model`) are the same as the fast filter's; the
filter mechanics (sigma points, unscented transform, gain, covariance update) are filterpy's.
The state transition integrates the paper's eqs. 3-5 with a classical fourth-order Runge-Kutta
step over the full (p, q, v) state; the attitude error is folded into the reference quaternion
after every update, outside filterpy (it only sees the 9-value error state).
"""

from __future__ import annotations

import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter

from pipeline.replay.ukf.model import (
    A_SLICE, ALPHA, BETA, KAPPA, N_X, FilterSetup, dives, euler_zyx, quat_from_rotvec, quat_mul, quat_normalize,
    quat_pitch, rotate, wrap_pi,
)


def _rates(p: np.ndarray, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Deterministic part of eqs. 3-5: p' = C(q) v, q' = 1/2 Omega(0) q = 0, v' = 0."""
    return np.array(rotate(q, v[0], v[1], v[2])), np.zeros(4), np.zeros(3)


def _rk4(p: np.ndarray, q: np.ndarray, v: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    k1 = _rates(p, q, v)
    k2 = _rates(p + 0.5 * dt * k1[0], q + 0.5 * dt * k1[1], v + 0.5 * dt * k1[2])
    k3 = _rates(p + 0.5 * dt * k2[0], q + 0.5 * dt * k2[1], v + 0.5 * dt * k2[2])
    k4 = _rates(p + dt * k3[0], q + dt * k3[1], v + dt * k3[2])
    step = [(a + 2 * b + 2 * c + d) * (dt / 6.0) for a, b, c, d in zip(k1, k2, k3, k4)]
    return p + step[0], np.array(quat_normalize(q + step[1])), v + step[2]


class ReferenceUkf:
    """The dead-reckoning UKF of one segment geometry, driven step by step through filterpy."""

    def __init__(self, su: FilterSetup):
        self.su = su
        points = MerweScaledSigmaPoints(N_X, alpha=ALPHA, beta=BETA, kappa=KAPPA)
        self.ukf = UnscentedKalmanFilter(dim_x=N_X, dim_z=3, dt=su.dt_s, hx=self._h_attitude, fx=self._f,
                                         points=points, residual_z=self._residual_z)
        self.ukf.x = np.zeros(N_X)
        self.ukf.x[6] = su.body_speed_mps
        self.ukf.P = np.diag(su.p0_diag)
        self.ukf.Q = su.q_discrete()
        self.q_ref = np.array(quat_pitch(-su.pitch_rad))
        self.diving = True
        self.depth_m = 0.0
        self.steps = 0

    def _q(self, x: np.ndarray) -> np.ndarray:
        return np.array(quat_mul(quat_from_rotvec(x[3], x[4], x[5]), self.q_ref))

    def _f(self, x: np.ndarray, dt: float) -> np.ndarray:
        p, _, v = _rk4(x[0:3], self._q(x), x[6:9], dt)
        return np.concatenate([p, x[3:6], v])

    def _h_attitude(self, x: np.ndarray) -> np.ndarray:
        return np.array(euler_zyx(self._q(x)))

    def _h_attitude_depth(self, x: np.ndarray) -> np.ndarray:
        return np.append(self._h_attitude(x), x[2])

    @staticmethod
    def _residual_z(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        y = np.subtract(a, b)
        y[0] = wrap_pi(y[0])
        return y

    def step(self) -> None:
        """One attitude period: pitch command, predict, attitude (+ depth) update, reset."""
        su, k = self.su, self.steps
        d_now = dives(k, su.dt_s, su.vertical_speed_mps, su.max_depth_m)
        if d_now != self.diving:
            turn = 2.0 * su.pitch_rad if self.diving else -2.0 * su.pitch_rad
            self.q_ref = np.array(quat_normalize(quat_mul(self.q_ref, quat_pitch(turn))))
            self.diving = d_now
        self.ukf.predict()
        self.depth_m += su.dt_s * su.vertical_speed_mps * (1.0 if self.diving else -1.0)
        pitch = -su.pitch_rad if self.diving else su.pitch_rad
        r_att = np.diag(su.r_att_rad2)
        if su.pressure_every and (k + 1) % su.pressure_every == 0:
            z = np.array([0.0, pitch, 0.0, self.depth_m])
            r = np.diag(np.append(su.r_att_rad2, su.r_depth_m2))
            self.ukf.update(z, R=r, hx=self._h_attitude_depth)
        else:
            self.ukf.update(np.array([0.0, pitch, 0.0]), R=r_att)
        self.q_ref = np.array(quat_normalize(quat_mul(quat_from_rotvec(*self.ukf.x[A_SLICE]), self.q_ref)))
        self.ukf.x[A_SLICE] = 0.0
        self.steps += 1

    @property
    def P(self) -> np.ndarray:
        return self.ukf.P.copy()


def run(su: FilterSetup, n_steps: int) -> np.ndarray:
    """Covariance (9, 9) after ``n_steps`` attitude steps of the reference filter."""
    f = ReferenceUkf(su)
    for _ in range(n_steps):
        f.step()
    return f.P
