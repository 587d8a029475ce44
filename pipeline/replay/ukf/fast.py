"""Fast continuous-discrete UKF of :mod:`pipeline.replay.ukf.model`, compiled with numba.

It is the filter of filterpy's ``UnscentedKalmanFilter`` driven as in
:mod:`pipeline.testing.ukf_reference` (sigma points from the upper Cholesky factor of
``(n + lambda) P``, the unscented transform, sigma points redrawn after the prediction,
``K = Pxz S^-1``, ``P <- P - K S K^T``), on fixed-size scratch arrays with no allocation per
step, with shortcuts that are identities in exact arithmetic: the prediction recomputes only
the position rows of P (f leaves attitude error and velocity unchanged), ``Pxz`` is formed
from the Cholesky columns (sigma - mean = +-column), ``K S K^T = K Pxz^T``, and sigma points
without attitude error reuse the reference attitude's Euler angles. The tests hold it to
filterpy within 1e-6 (it agrees to ~1e-13). :func:`run_groups` runs many segment geometries
in parallel (numba ``prange``); :func:`run_series` does so keeping the position covariance of
every step.

The measurements are the noise-free nominal ones (zero expected innovation): the covariance
is then a deterministic function of (segment time, depth, pitch, speed, noise model), which
lets one run to the longest segment of a geometry give the covariance of every shorter one.
"""

from __future__ import annotations

import math
import threading

import numpy as np
import numba
from numba import njit, prange

from pipeline.replay.ukf.model import (
    LAMBDA, N_X, FilterSetup, dives, euler_zyx, quat_from_rotvec, quat_mul, quat_normalize, quat_pitch, rotate, weights,
    wrap_pi,
)
from pipeline.errors import ReplayError

_NS = 2 * N_X + 1
#: length of a filter state (:func:`_run`): steps taken, diving, depth (m), reference quaternion,
#: x (N_X), P (N_X x N_X)
STATE_SIZE = 7 + N_X + N_X * N_X
#: one parallel launch at a time: each uses every core already, and numba's fallback
#: "workqueue" threading layer (when no OpenMP/TBB runtime is found) aborts on concurrent
#: launches from several threads (the driver's threads scheduler runs missions in threads)
_LAUNCH = threading.Lock()


@njit(cache=True)
def _chol_rows(a, scale, out):
    """Rows of the upper Cholesky factor U of ``scale * a`` (U^T U = scale a, read from the upper
    triangle like scipy.linalg.cholesky), stored transposed: ``out[:, k]`` = U[k]. False if not PD."""
    n = a.shape[0]
    for j in range(n):
        s = scale * a[j, j]
        for k in range(j):
            s -= out[j, k] * out[j, k]
        if not s > 0.0:
            return False
        d = math.sqrt(s)
        out[j, j] = d
        inv_d = 1.0 / d
        for i in range(j + 1, n):
            t = scale * a[j, i]
            for k in range(j):
                t -= out[i, k] * out[j, k]
            out[i, j] = t * inv_d
        for i in range(j):
            out[i, j] = 0.0
    return True


@njit(cache=True)
def _sigmas(x, p, lam, chol, out):
    n = x.shape[0]
    if not _chol_rows(p, n + lam, chol):
        return False
    for j in range(n):
        out[0, j] = x[j]
    for k in range(n):
        for j in range(n):
            out[1 + k, j] = x[j] + chol[j, k]
            out[1 + n + k, j] = x[j] - chol[j, k]
    return True


@njit(cache=True)
def _invert(a, out, work):
    """Inverse of a small square matrix by Gauss-Jordan elimination with partial pivoting."""
    m = a.shape[0]
    for i in range(m):
        for j in range(m):
            work[i, j] = a[i, j]
            out[i, j] = 1.0 if i == j else 0.0
    for c in range(m):
        piv = c
        for r in range(c + 1, m):
            if abs(work[r, c]) > abs(work[piv, c]):
                piv = r
        for j in range(m):
            work[c, j], work[piv, j] = work[piv, j], work[c, j]
            out[c, j], out[piv, j] = out[piv, j], out[c, j]
        d = work[c, c]
        for j in range(m):
            work[c, j] /= d
            out[c, j] /= d
        for r in range(m):
            if r != c:
                f = work[r, c]
                for j in range(m):
                    work[r, j] -= f * work[c, j]
                    out[r, j] -= f * out[c, j]


@njit(cache=True, fastmath=True)
def _run(n_steps, dt, every, pitch, speed, max_depth, q_diag, r_diag, p0_diag, wm, wc, lam,
         report_steps, out, series, state):
    """Run one segment; ``out[j]`` gets P after ``report_steps[j]`` steps (sorted) and, unless
    ``series`` is empty, ``series[k - k0]`` the (Pxx, Pxy, Pyy, Pzz) of P after k steps, for
    k = k0 .. n_steps. ``state`` (:data:`STATE_SIZE`) holds the filter after ``k0 = state[0]``
    steps (k0 = 0: the start, the rest unused) and gets the filter after ``n_steps``: a run
    resumed from it takes the same steps as one from the start. 0 = ok, 1 = covariance lost
    positive definiteness."""
    n = N_X
    x = np.zeros(n)
    p = np.zeros((n, n))
    body_speed = speed / math.cos(pitch)
    w_vert = speed * math.tan(pitch)
    k0 = int(state[0])
    if k0 == 0:
        for i in range(n):
            p[i, i] = p0_diag[i]
        x[6] = body_speed
        qref = quat_pitch(-pitch)
        diving = True
        depth = 0.0
    else:
        diving, depth = state[1] > 0.5, state[2]
        qref = (state[3], state[4], state[5], state[6])
        for a in range(n):
            x[a] = state[7 + a]
            for b in range(n):
                p[a, b] = state[7 + n + a * n + b]
    chol = np.zeros((n, n))
    sig = np.zeros((_NS, n))
    dev = np.zeros((_NS, n))
    zs = np.zeros((_NS, 4))
    zp = np.zeros(4)
    s = np.zeros((4, 4))
    si = np.zeros((4, 4))
    work = np.zeros((4, 4))
    pxz = np.zeros((n, 4))
    kg = np.zeros((n, 4))
    z = np.zeros(4)
    keep = series.shape[0] > 0
    if keep:
        series[0, 0], series[0, 1], series[0, 2], series[0, 3] = p[0, 0], p[0, 1], p[1, 1], p[2, 2]
    j = 0
    while j < report_steps.shape[0] and report_steps[j] == k0:
        out[j, :, :] = p
        j += 1
    for k in range(k0, n_steps):
        d_now = dives(k, dt, w_vert, max_depth)
        if d_now != diving:
            qref = quat_normalize(quat_mul(qref, quat_pitch(2.0 * pitch if diving else -2.0 * pitch)))
            diving = d_now
        # ---- predict: sigma points through p += dt C(q) v, unscented transform, + Q
        if not _sigmas(x, p, lam, chol, sig):
            return 1
        for i in range(_NS):
            if sig[i, 3] == 0.0 and sig[i, 4] == 0.0 and sig[i, 5] == 0.0:
                q = qref  # exp(0) = identity: the velocity and centre sigma points
            else:
                q = quat_mul(quat_from_rotvec(sig[i, 3], sig[i, 4], sig[i, 5]), qref)
            vw = rotate(q, sig[i, 6], sig[i, 7], sig[i, 8])
            sig[i, 0] += dt * vw[0]
            sig[i, 1] += dt * vw[1]
            sig[i, 2] += dt * vw[2]
        # f leaves (dtheta, v) unchanged, so their mean and covariance block are x and P
        # themselves (the unscented transform reproduces them exactly up to rounding): only the
        # position rows are recomputed
        for a in range(3):
            acc = 0.0
            for i in range(_NS):
                acc += wm[i] * sig[i, a]
            x[a] = acc
        for i in range(_NS):
            for a in range(n):
                dev[i, a] = sig[i, a] - x[a]
        for a in range(3):
            for b in range(a, n):
                acc = 0.0
                for i in range(_NS):
                    acc += wc[i] * dev[i, a] * dev[i, b]
                p[a, b] = acc
                p[b, a] = acc
        for a in range(n):
            p[a, a] += q_diag[a]
        # ---- update: redrawn sigma points through h = (heading, pitch, roll[, depth])
        depth += dt * w_vert * (1.0 if diving else -1.0)
        m = 4 if every > 0 and (k + 1) % every == 0 else 3
        if not _sigmas(x, p, lam, chol, sig):
            return 1
        e_ref = euler_zyx(qref)
        for i in range(_NS):
            if sig[i, 3] == 0.0 and sig[i, 4] == 0.0 and sig[i, 5] == 0.0:
                e = e_ref  # the velocity and centre sigma points carry no attitude error
            else:
                e = euler_zyx(quat_mul(quat_from_rotvec(sig[i, 3], sig[i, 4], sig[i, 5]), qref))
            zs[i, 0], zs[i, 1], zs[i, 2], zs[i, 3] = e[0], e[1], e[2], sig[i, 2]
        for c in range(m):
            acc = 0.0
            for i in range(_NS):
                acc += wm[i] * zs[i, c]
            zp[c] = acc
        for i in range(_NS):
            zs[i, 0] = wrap_pi(zs[i, 0] - zp[0])
            for c in range(1, m):
                zs[i, c] -= zp[c]
        for c in range(m):
            for d in range(m):
                acc = 0.0
                for i in range(_NS):
                    acc += wc[i] * zs[i, c] * zs[i, d]
                s[c, d] = acc + (r_diag[c] if c == d else 0.0)
        for a in range(n):  # sigma i - x = +-(column k of the lower factor), zero for i = 0
            for c in range(m):
                acc = 0.0
                for kk in range(a + 1):
                    acc += chol[a, kk] * (zs[1 + kk, c] - zs[1 + n + kk, c])
                pxz[a, c] = wc[1] * acc
        _invert(s[:m, :m], si[:m, :m], work[:m, :m])
        z[0], z[1], z[2], z[3] = 0.0, (-pitch if diving else pitch), 0.0, depth
        z[0] = wrap_pi(z[0] - zp[0])
        for c in range(1, m):
            z[c] -= zp[c]
        for a in range(n):
            for c in range(m):
                acc = 0.0
                for d in range(m):
                    acc += pxz[a, d] * si[d, c]
                kg[a, c] = acc
        for a in range(n):
            acc = 0.0
            for c in range(m):
                acc += kg[a, c] * z[c]
            x[a] += acc
        for a in range(n):  # K S K^T = K Pxz^T (symmetric)
            for b in range(a, n):
                acc = 0.0
                for c in range(m):
                    acc += kg[a, c] * pxz[b, c]
                p[a, b] -= acc
                if b != a:
                    p[b, a] = p[a, b]
        # ---- reset: fold the attitude error into the reference quaternion
        qref = quat_normalize(quat_mul(quat_from_rotvec(x[3], x[4], x[5]), qref))
        x[3] = x[4] = x[5] = 0.0
        while j < report_steps.shape[0] and report_steps[j] == k + 1:
            out[j, :, :] = p
            j += 1
        if keep:
            r = k + 1 - k0
            series[r, 0], series[r, 1], series[r, 2], series[r, 3] = p[0, 0], p[0, 1], p[1, 1], p[2, 2]
    state[0], state[1], state[2] = n_steps, 1.0 if diving else 0.0, depth
    state[3], state[4], state[5], state[6] = qref[0], qref[1], qref[2], qref[3]
    for a in range(n):
        state[7 + a] = x[a]
        for b in range(n):
            state[7 + n + a * n + b] = p[a, b]
    return 0


@njit(cache=True, parallel=True)
def _run_groups(n_steps, dt, every, pitch, speed, max_depth, q_diag, r_diag, p0_diag, wm, wc, lam,
                offsets, report_steps, out, series_offsets, series, states, status):
    for g in prange(n_steps.shape[0]):
        lo, hi = offsets[g], offsets[g + 1]
        status[g] = _run(n_steps[g], dt, every, pitch[g], speed[g], max_depth[g], q_diag, r_diag, p0_diag,
                         wm, wc, lam, report_steps[lo:hi], out[lo:hi],
                         series[series_offsets[g]:series_offsets[g + 1]], states[g])


def _noise_arrays(su: FilterSetup) -> tuple[np.ndarray, np.ndarray]:
    return np.diag(su.q_discrete()).copy(), np.append(su.r_att_rad2, su.r_depth_m2)


def run_groups(su: FilterSetup, max_depth_m: np.ndarray, pitch_rad: np.ndarray, speed_mps: np.ndarray,
               report_steps: list[np.ndarray]) -> list[np.ndarray]:
    """Run the filter for g segment geometries in parallel.

    Parameters
    ----------
    su : FilterSetup
        Noise model, rates and step (its geometry fields are ignored here).
    max_depth_m, pitch_rad, speed_mps : numpy.ndarray, shape (g,)
        Yo depth (m), pitch (rad) and horizontal speed (m/s) of each geometry.
    report_steps : list of g int arrays
        Attitude steps (of ``su.dt_s``) after which to return the covariance.

    Returns
    -------
    list of g arrays of shape (len(report_steps[i]), 9, 9)
        The state covariance (SI units, track frame) at each requested step, in the given order.
    """
    return _launch(su, max_depth_m, pitch_rad, speed_mps, report_steps, keep_series=False)[0]


def run_series(su: FilterSetup, max_depth_m: np.ndarray, pitch_rad: np.ndarray, speed_mps: np.ndarray,
               n_steps: np.ndarray, states: np.ndarray | None = None) -> tuple[list[np.ndarray], np.ndarray]:
    """Position covariance after every step, for g geometries in parallel.

    Parameters are those of :func:`run_groups`, with ``n_steps`` (g,) the steps to run to and
    ``states`` (g, :data:`STATE_SIZE`) the filters to resume (as returned by an earlier call;
    None or a row of zeros: from the start). Returns g arrays of shape (n_steps[i] - k0 + 1, 4):
    (Pxx, Pxy, Pyy, Pzz) (m^2, track frame) after k0 .. n_steps[i] steps (k0 the steps a
    resumed state had taken, else 0), and the states after ``n_steps`` (g, STATE_SIZE). A
    resumed run gives the very numbers of one from the start.
    """
    n_steps = np.asarray(n_steps, dtype=np.int64)
    states = np.zeros((n_steps.size, STATE_SIZE)) if states is None else np.array(states, dtype=float)
    if np.any(states[:, 0] > n_steps):
        raise ReplayError("ukf run_series: a resumed filter is already past the steps asked for")
    steps = [np.array([n], dtype=np.int64) for n in n_steps]
    _, series, states = _launch(su, max_depth_m, pitch_rad, speed_mps, steps, keep_series=True, states=states)
    return series, states


def _launch(su: FilterSetup, max_depth_m, pitch_rad, speed_mps, report_steps: list[np.ndarray],
            keep_series: bool, states: np.ndarray | None = None
            ) -> tuple[list[np.ndarray], list[np.ndarray], np.ndarray]:
    wm, wc = weights()
    q_diag, r_diag = _noise_arrays(su)
    steps = [np.asarray(r, dtype=np.int64) for r in report_steps]
    # longest runs first, handed out one at a time: the cores finish together
    launch = np.argsort([-int(r.max(initial=0)) for r in steps], kind="stable")
    orders = [np.argsort(steps[g], kind="stable") for g in launch]
    sorted_steps = [steps[g][o] for g, o in zip(launch, orders)]
    offsets = np.zeros(len(sorted_steps) + 1, dtype=np.int64)
    offsets[1:] = np.cumsum([len(r) for r in sorted_steps])
    flat = np.concatenate(sorted_steps) if sorted_steps else np.zeros(0, np.int64)
    n_steps = np.array([int(r.max(initial=0)) for r in sorted_steps], dtype=np.int64)
    out = np.zeros((flat.shape[0], N_X, N_X))
    start = np.zeros((len(steps), STATE_SIZE)) if states is None else np.asarray(states, float)
    run_states = np.ascontiguousarray(start[launch]) if len(steps) else np.zeros((0, STATE_SIZE))
    series_offsets = np.zeros(len(sorted_steps) + 1, dtype=np.int64)
    if keep_series:
        series_offsets[1:] = np.cumsum(n_steps - run_states[:, 0].astype(np.int64) + 1)
    series = np.zeros((series_offsets[-1], 4))
    status = np.zeros(len(sorted_steps), dtype=np.int64)
    pitch, speed, depth = (np.ascontiguousarray(np.asarray(a, dtype=float)[launch])
                           for a in (pitch_rad, speed_mps, max_depth_m))
    with _LAUNCH, numba.parallel_chunksize(1):
        _run_groups(n_steps, su.dt_s, su.pressure_every, pitch, speed, depth, q_diag, r_diag, su.p0_diag,
                    wm, wc, LAMBDA, offsets, flat, out, series_offsets, series, run_states, status)
    if status.any():
        bad = np.flatnonzero(status)
        raise ReplayError(f"UKF covariance lost positive definiteness for {bad.size} geometry(ies) "
                          f"(first: depth {depth[bad[0]]} m); check the [ukf] noise model for extreme values")
    result: list[np.ndarray] = [np.empty(0)] * len(steps)
    kept: list[np.ndarray] = [np.empty((0, 4))] * len(steps)
    end = np.empty_like(run_states)
    for i, (g, o) in enumerate(zip(launch, orders)):
        block = out[offsets[i]:offsets[i + 1]]
        back = np.empty_like(block)
        back[o] = block
        result[g] = back
        kept[g] = series[series_offsets[i]:series_offsets[i + 1]].copy()
        end[g] = run_states[i]
    return result, kept, end


def run(su: FilterSetup, report_steps: np.ndarray) -> np.ndarray:
    """Covariances (len(report_steps), 9, 9) of one segment geometry after the given steps."""
    return run_groups(su, np.array([su.max_depth_m]), np.array([su.pitch_rad]), np.array([su.speed_mps]),
                      [np.asarray(report_steps)])[0]

