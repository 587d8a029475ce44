"""Kinematic sawtooth flight of a Slocum glider through an ocean model.

The glider flies at a horizontal through-water speed U along a fixed heading while it yos
between the surface and ``max_depth_m`` at a constant pitch; the ocean current at its depth,
position and time adds to that. Positions are integrated in the azimuthal-equidistant frame
of the start point (:func:`pipeline.geo.enu` / :func:`pipeline.geo.offset`), so a flight
without current ends exactly ``U * duration`` metres along the heading's geodesic.

Integration. The current is sampled on a time grid (every ``time_step_s`` plus the end of each
segment) and integrated with the trapezoidal rule. Because the current at a point depends on
where the glider is, the track is found by waveform relaxation: the currents of all segments
are sampled in one vectorised call at the positions of the previous pass, integrated, and the
passes repeat until no sample moves by more than ``TRACK_TOLERANCE_M``. Each pass shrinks the
change by about (current gradient x time span), so ``WHOLE_TRACK_PASSES`` passes over the whole
track settle a uniform current (one pass, the second confirms it) and realistic ones; flights
through stronger gradients are then relaxed window by window (``WINDOW_S`` seconds).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline import geo
from pipeline.errors import ReplayError
from pipeline.ocean.base import OceanReader

#: the track is accepted when a relaxation pass moves no sample by more than this (m)
TRACK_TOLERANCE_M = 0.01
#: at most this many relaxation passes per window (a current varying so strongly that it needs
#: more is flagged through Flight.converged)
MAX_PASSES = 8
#: relaxation passes over the whole track before the flights that have not settled are
#: relaxed window by window
WHOLE_TRACK_PASSES = 4
#: length of the relaxation windows (s): within a window the track moves by about
#: (current gradient x window) of the previous pass's change, so a few passes suffice
WINDOW_S = 1800.0
#: segments flown together, in order of duration: a batch's (n, k) time grid is as long as its
#: longest member, so one long flight does not pad every segment of a mission to its length
BATCH_SEGMENTS = 64


def batches(duration_s: np.ndarray) -> list[np.ndarray]:
    """Row indices in batches of :data:`BATCH_SEGMENTS`, shortest ``duration_s`` first (NaN as 0)."""
    order = np.argsort(np.nan_to_num(np.asarray(duration_s, float), nan=0.0), kind="stable")
    return [order[i:i + BATCH_SEGMENTS] for i in range(0, order.size, BATCH_SEGMENTS)]


@dataclass(frozen=True)
class Flight:
    """Result of :func:`fly` for n segments.

    ``inside`` is True where every sample of the segment had a valid current (elsewhere the
    missing current was taken as zero and the segment must be flagged ``outside_ocean``);
    ``converged`` is True where the track relaxation met its tolerance. Track arrays have shape
    (n, k), NaN (NaT for times) beyond each segment's duration, and are None unless
    ``track=True``.
    """

    end_lat_deg: np.ndarray
    end_lon_deg: np.ndarray
    end_east_m: np.ndarray
    end_north_m: np.ndarray
    inside: np.ndarray
    converged: np.ndarray
    time_utc: np.ndarray | None = None
    lat_deg: np.ndarray | None = None
    lon_deg: np.ndarray | None = None
    depth_m: np.ndarray | None = None
    u_east_mps: np.ndarray | None = None
    v_north_mps: np.ndarray | None = None


def sawtooth_depth_m(elapsed_s, max_depth_m, pitch_deg, speed_mps) -> np.ndarray:
    """Depth (m, positive down) of a glider yoing from the surface to ``max_depth_m`` and back.

    Parameters
    ----------
    elapsed_s : array_like
        Time since the dive started (s).
    max_depth_m : array_like
        Yo turning depth (m).
    pitch_deg : array_like
        Pitch magnitude of both dive and climb (deg).
    speed_mps : array_like
        Horizontal through-water speed U (m/s); the vertical speed is U tan(pitch).

    Returns
    -------
    numpy.ndarray
        Depth (m), the broadcast shape of the inputs; a triangle wave of period
        2 max_depth / (U tan pitch).
    """
    t, d, p, u = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (elapsed_s, max_depth_m, pitch_deg, speed_mps)))
    w_mps = u * np.tan(np.deg2rad(p))
    phase_m = np.mod(t * w_mps, 2.0 * d)
    return np.where(phase_m <= d, phase_m, 2.0 * d - phase_m)


def yo_period_s(max_depth_m, pitch_deg, speed_mps) -> np.ndarray:
    """Duration (s) of one yo (surface to ``max_depth_m`` and back) at pitch and speed U."""
    d, p, u = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (max_depth_m, pitch_deg, speed_mps)))
    return 2.0 * d / (u * np.tan(np.deg2rad(p)))


def whole_yo_duration_s(duration_s, max_depth_m, pitch_deg, speed_mps) -> np.ndarray:
    """``duration_s`` rounded to a whole number of yos (at least one), as a glider ends a segment:
    it does not start a yo that would overshoot by more than half a yo."""
    period_s = yo_period_s(max_depth_m, pitch_deg, speed_mps)
    dur = np.asarray(duration_s, dtype=float)
    return np.where(dur > 0, np.maximum(np.rint(dur / period_s), 1.0) * period_s, dur)


@dataclass(frozen=True)
class _Grid:
    """Per-segment time grid: columns j * dt, and the segment's end in its last column."""

    t_s: np.ndarray      # (n, k) seconds since start, NaN beyond the end
    valid: np.ndarray    # (n, k) bool
    last: np.ndarray     # (n,) index of the end column


def _n_steps(duration_s: np.ndarray, time_step_s: float) -> np.ndarray:
    return np.maximum(np.ceil(duration_s / time_step_s - 1e-9).astype(np.int64), 0)


def _grid(duration_s: np.ndarray, time_step_s: float) -> _Grid:
    n_steps = _n_steps(duration_s, time_step_s)
    k = int(n_steps.max(initial=0)) + 1
    j = np.arange(k)[None, :]
    t = np.minimum(j * time_step_s, duration_s[:, None])
    valid = j <= n_steps[:, None]
    return _Grid(np.where(valid, t, np.nan), valid, n_steps)


def _cumtrapz(v: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Cumulative trapezoidal integral along axis 1 (0 in the first column; NaN-padded tails
    contribute nothing)."""
    dt = np.diff(t, axis=1)
    inc = np.nan_to_num(0.5 * (v[:, 1:] + v[:, :-1]) * dt)
    out = np.zeros_like(v)
    np.cumsum(inc, axis=1, out=out[:, 1:])
    return out


def _fly_enu(lat0, lon0, heading_deg, duration_s, start_ns, ocean, speed_mps, pitch_deg, max_depth_m,
             time_step_s, drift_guess=None, max_passes=MAX_PASSES, track_tolerance_m=TRACK_TOLERANCE_M, bias=None):
    """Core of :func:`fly` in the start point's local frame.

    Returns (east_m, north_m, depth_m, u, v, times_ns, grid, inside, converged, drift) with the
    (n, k) track arrays. ``drift_guess`` (drift_east_m, drift_north_m) of shape (n, k') warm-starts
    the relaxation (e.g. from the previous fixed-point iteration of the ocean aim); with a guess
    at most ``max_passes`` whole-track passes are made (no windows) and ``converged`` says
    whether the last one moved the track by less than ``track_tolerance_m``. ``bias``
    (east_mps, north_mps) of shape (n,) is a constant current added to every sample of a row
    (a forecast that is the model plus a bias).
    """
    grid = _grid(duration_s, time_step_s)
    n, k = grid.t_s.shape
    h = np.deg2rad(heading_deg)
    t0 = np.nan_to_num(grid.t_s)
    east_w = (speed_mps * np.sin(h))[:, None] * t0
    north_w = (speed_mps * np.cos(h))[:, None] * t0
    depth = np.where(grid.valid, sawtooth_depth_m(t0, max_depth_m[:, None], pitch_deg[:, None], speed_mps[:, None]), np.nan)
    times = start_ns[:, None] + np.rint(t0 * 1e9).astype("timedelta64[ns]")
    drift_e, drift_n = np.zeros((n, k)), np.zeros((n, k))
    if drift_guess is not None:
        kk = min(k, drift_guess[0].shape[1])
        drift_e[:, :kk], drift_n[:, :kk] = drift_guess[0][:, :kk], drift_guess[1][:, :kk]
        drift_e[:, kk:], drift_n[:, kk:] = drift_e[:, kk - 1:kk], drift_n[:, kk - 1:kk]
    u, v = np.zeros((n, k)), np.zeros((n, k))
    ok = np.ones((n, k), dtype=bool)

    def relax(j0: int, j1: int, first: int, todo: np.ndarray, passes: int) -> np.ndarray:
        """Relaxation passes over columns j0..j1 (sampling first..j1) of the rows ``todo``;
        returns the rows that did not settle."""
        in_win = grid.valid[:, first:j1 + 1]
        active = in_win.any(axis=1) & todo
        for _ in range(passes):
            if not active.any():
                break
            r, c = np.nonzero(in_win & active[:, None])
            c = c + first
            lat, lon = geo.offset(lat0[r], lon0[r], east_w[r, c] + drift_e[r, c], north_w[r, c] + drift_n[r, c])
            s = ocean.sample(times[r, c], lat, lon, depth[r, c])
            good = np.asarray(s.ok, dtype=bool) & np.isfinite(s.u_east_mps) & np.isfinite(s.v_north_mps)
            u[r, c] = np.where(good, s.u_east_mps, 0.0) + (bias[0][r] if bias is not None else 0.0)
            v[r, c] = np.where(good, s.v_north_mps, 0.0) + (bias[1][r] if bias is not None else 0.0)
            ok[r, c] = good
            idx = np.nonzero(active)[0]
            t_w = grid.t_s[idx, j0:j1 + 1]
            new_e = drift_e[idx, j0:j0 + 1] + _cumtrapz(u[idx, j0:j1 + 1], t_w)
            new_n = drift_n[idx, j0:j0 + 1] + _cumtrapz(v[idx, j0:j1 + 1], t_w)
            moved = np.hypot(new_e - drift_e[idx, j0:j1 + 1], new_n - drift_n[idx, j0:j1 + 1])
            change = np.max(np.where(np.isfinite(t_w), moved, 0.0), axis=1, initial=0.0)
            drift_e[idx, j0:j1 + 1], drift_n[idx, j0:j1 + 1] = new_e, new_n
            active[idx[change < track_tolerance_m]] = False
        return active

    everyone = np.ones(n, dtype=bool)
    if drift_guess is not None:
        converged = ~relax(0, k - 1, 0, everyone, max_passes)
    else:
        # whole-track passes settle most flights; windows finish those in strong gradients
        todo = relax(0, k - 1, 0, everyone, WHOLE_TRACK_PASSES)
        converged = np.ones(n, dtype=bool)
        width = max(int(round(WINDOW_S / time_step_s)), 1)
        for j0 in range(0, max(k - 1, 1), width) if todo.any() else ():
            converged &= ~relax(j0, min(j0 + width, k - 1), 0 if j0 == 0 else j0 + 1, todo, max_passes)
    inside = np.all(ok | ~grid.valid, axis=1)
    east = np.where(grid.valid, east_w + drift_e, np.nan)
    north = np.where(grid.valid, north_w + drift_n, np.nan)
    return east, north, depth, u, v, times, grid, inside, converged, (drift_e, drift_n)


def _as_inputs(**arrays):
    out = np.broadcast_arrays(*(np.atleast_1d(np.asarray(a, dtype=float)) for a in arrays.values()))
    return dict(zip(arrays, out))


def fly(lat0_deg, lon0_deg, heading_deg, duration_s, start_time_utc, ocean: OceanReader, *, speed_mps,
        pitch_deg, max_depth_m, time_step_s: float = 20.0, track: bool = False) -> Flight:
    """Fly n glider segments along fixed headings through an ocean model.

    Parameters
    ----------
    lat0_deg, lon0_deg : array_like, shape (n,)
        Dive position L (deg).
    heading_deg : array_like, shape (n,)
        Heading through the water, clockwise from true north (deg).
    duration_s : array_like, shape (n,)
        Flight time of each segment (s), >= 0.
    start_time_utc : array_like of datetime64, shape (n,)
        Dive time (UTC).
    ocean : OceanReader
        Source of the currents at the glider's time, position and sawtooth depth.
    speed_mps, pitch_deg, max_depth_m : array_like, shape (n,) or scalar
        Horizontal through-water speed U (m/s), yo pitch (deg), yo depth (m).
    time_step_s : float
        Current sampling / integration step (s).
    track : bool
        Also return the per-sample track arrays.

    Returns
    -------
    Flight
        Surfacing positions, ``inside`` / ``converged`` flags and, with ``track``, the track.
    """
    a = _as_inputs(lat=lat0_deg, lon=lon0_deg, heading=heading_deg, duration=duration_s,
                   speed=speed_mps, pitch=pitch_deg, depth=max_depth_m)
    start_ns = np.broadcast_to(np.atleast_1d(np.asarray(start_time_utc, dtype="datetime64[ns]")), a["lat"].shape)
    bad = ~np.isfinite(a["duration"]) | (a["duration"] < 0) | np.isnat(start_ns)
    if bad.any():
        raise ReplayError(f"fly(): {int(bad.sum())} segment(s) have a negative, NaN or NaT duration/start time; "
                          "pass finite durations >= 0 and valid UTC start times")
    if time_step_s <= 0:
        raise ReplayError(f"fly(): time_step_s must be > 0, got {time_step_s!r}")
    n = a["lat"].size
    end_e, end_n = np.full(n, np.nan), np.full(n, np.nan)
    inside, converged = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
    k_all = int(_n_steps(a["duration"], time_step_s).max(initial=0)) + 1
    names = ("lat", "lon", "depth", "u", "v")
    out = {name: np.full((n, k_all), np.nan) for name in names} if track else {}
    t_out = np.full((n, k_all), np.datetime64("NaT", "ns")) if track else None
    for rows in batches(a["duration"]):
        east, north, depth, u, v, times, grid, ins, conv, _ = _fly_enu(
            *(a[x][rows] for x in ("lat", "lon", "heading", "duration")), start_ns[rows], ocean,
            *(a[x][rows] for x in ("speed", "pitch", "depth")), float(time_step_s))
        i = np.arange(rows.size)
        end_e[rows], end_n[rows] = east[i, grid.last], north[i, grid.last]
        inside[rows], converged[rows] = ins, conv
        if track:
            r, c = np.nonzero(grid.valid)
            lat, lon = geo.offset(a["lat"][rows][r], a["lon"][rows][r], east[r, c], north[r, c])
            for name, values in zip(names, (lat, lon, depth[r, c], u[r, c], v[r, c])):
                out[name][rows[r], c] = values
            t_out[rows[r], c] = times[r, c]
    end_lat, end_lon = geo.offset(a["lat"], a["lon"], end_e, end_n)
    if not track:
        return Flight(end_lat, end_lon, end_e, end_n, inside, converged)
    return Flight(end_lat, end_lon, end_e, end_n, inside, converged, t_out, out["lat"], out["lon"], out["depth"],
                  out["u"], out["v"])
