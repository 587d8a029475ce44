"""Dead-reckoning error model: a continuous-discrete UKF fusing attitude and pressure on a
straight sawtooth segment (paper section "Dead reckoning error estimation"; ``docs/ukf.md``).

* :func:`dead_reckoning_ellipses`: the paper's computation, 3-sigma ellipses at along-track
  distances of one segment geometry.
* :func:`segment_ellipses`: the ellipse at the surfacing of every replayed segment.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from pipeline.config import MAX_WAYPOINT_RANGE_M, PAPER_MAX_DEPTH_M, PAPER_PITCH_DEG, PAPER_SPEED_MPS, UkfNoise
from pipeline.errors import ConfigError
from pipeline.log import get_logger
from pipeline.replay.ukf import fast, model, store
from pipeline.replay.ukf.store import node_store

log = get_logger(__name__)

#: segments are grouped by pitch and speed after rounding to these resolutions; within a group
#: the filter runs at the depth nodes DEPTH_NODE_RATIO**k (m) bracketing the segments' depths
#: (see segment_ellipses)
PITCH_RESOLUTION_DEG = 0.01
SPEED_RESOLUTION_MPS = 1e-4
DEPTH_NODE_RATIO = 1.1
#: the depth nodes' covariance series (32 bytes per 0.2 s step) are kept across calls, with the
#: filter's state at their end, the replay calling segment_ellipses twice per mission on nodes
#: the missions share: a node a later call needs longer is resumed, not run again; the least
#: recently used are dropped beyond this size
NODE_CACHE_BYTES = 128 * 2**20
_NODES: OrderedDict[tuple, np.ndarray] = OrderedDict()
#: the filter state (fast.STATE_SIZE) at the end of each series of _NODES, by the same key
_NODE_STATES: dict[tuple, np.ndarray] = {}
_NODES_LOCK = threading.Lock()


def clear_node_cache() -> None:
    """Forget every cached depth node (a worker between deployments; a benchmark timing a cold
    cache)."""
    with _NODES_LOCK:
        _NODES.clear()
        _NODE_STATES.clear()


@dataclass(frozen=True)
class Ellipse:
    """3-sigma horizontal position ellipse at an along-track distance.

    ``orientation_deg`` is the major axis relative to the track direction, clockwise (towards
    starboard) seen from above, [0, 180): 90 means across the track. ``area_m2`` = pi a b.
    """

    distance_m: float
    semi_major_m: float
    semi_minor_m: float
    orientation_deg: float
    area_m2: float

    def to_dict(self) -> dict[str, float]:
        return {k: float(getattr(self, k)) for k in ("distance_m", "semi_major_m", "semi_minor_m",
                                                      "orientation_deg", "area_m2")}


def _steps(length_m: np.ndarray, speed_mps: np.ndarray, dt_s: float) -> np.ndarray:
    return np.rint(length_m / speed_mps / dt_s).astype(np.int64)


def _summaries(cov: np.ndarray) -> dict[str, np.ndarray]:
    major, minor, orient = model.ellipse_axes(cov[:, 0, 0], cov[:, 0, 1], cov[:, 1, 1])
    return {"semi_major_m": major, "semi_minor_m": minor, "orientation_deg": orient,
            "area_m2": np.pi * major * minor, "vertical_m": model.N_SIGMA * np.sqrt(np.maximum(cov[:, 2, 2], 0.0))}


def dead_reckoning_ellipses(distances_m, *, max_depth_m: float = PAPER_MAX_DEPTH_M, pitch_deg: float = PAPER_PITCH_DEG,
                            speed_mps: float = PAPER_SPEED_MPS, noise: UkfNoise = UkfNoise(),
                            pressure: bool = True) -> list[Ellipse]:
    """3-sigma dead-reckoning ellipses of a straight sawtooth segment at along-track distances.

    Parameters
    ----------
    distances_m : array_like
        Along-track (horizontal) distances from the dive (m), each > 0. The glider keeps yoing
        to the farthest one.
    max_depth_m, pitch_deg, speed_mps : float
        Yo depth (m), dive/climb pitch (deg) and horizontal through-water speed (m/s).
    noise : UkfNoise
        Sensor and process noise model.
    pressure : bool
        Fuse the depth sensor (False: attitude only, the paper's Fig. 2).

    Returns
    -------
    list of Ellipse
        One per distance, in the given order. Distances are flown on the attitude-step grid
        (1 / attitude_rate_hz s, i.e. to within U / (2 rate) = 0.02 m).

    Raises
    ------
    ConfigError
        A distance that is not finite and > 0, or a bad geometry / noise model.
    """
    d = np.atleast_1d(np.asarray(distances_m, dtype=float))
    if d.size == 0 or not np.all(np.isfinite(d) & (d > 0)):
        raise ConfigError(f"ukf: distances must be finite and > 0 m (the ellipse of a zero-length segment is a "
                          f"point), got {d.tolist()!r}")
    su = model.setup(noise, max_depth_m=max_depth_m, pitch_deg=pitch_deg, speed_mps=speed_mps, pressure=pressure)
    cov = fast.run(su, _steps(d, np.asarray(speed_mps, float), su.dt_s))
    s = _summaries(cov)
    return [Ellipse(float(d[i]), float(s["semi_major_m"][i]), float(s["semi_minor_m"][i]),
                    float(s["orientation_deg"][i]), float(s["area_m2"][i])) for i in range(d.size)]


def _node_reads(n_steps: np.ndarray, depth_m: np.ndarray, every: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bracketing depth nodes of each segment and the steps at which to read them.

    Returns the node indices ``k`` (node depth ``DEPTH_NODE_RATIO**k``, m) below and above each
    depth (equal when the depth is on a node), the interpolation weight of the upper node
    (linear in log depth) and, per node, the step at the same yo phase: ``n_steps * node /
    depth`` (the same number of half-yos), moved by whole depth-update periods ``every`` at most
    ``every / 2`` steps so that the time since the last depth update is the segment's own.
    """
    k = np.log(depth_m) / np.log(DEPTH_NODE_RATIO)
    k = np.where(np.abs(k - np.rint(k)) < 1e-9, np.rint(k), k)  # on a node despite rounding
    lo = np.floor(k)
    f = k - lo
    hi = np.where(f == 0.0, lo, lo + 1.0)
    reads = []
    for node in (lo, hi):
        scaled = n_steps * DEPTH_NODE_RATIO**node / depth_m
        if every > 0:
            r = n_steps + every * np.rint((scaled - n_steps) / every).astype(np.int64)
            reads.append(np.where(r < 0, r + every, r))  # r >= -every / 2
        else:
            reads.append(np.rint(scaled).astype(np.int64))
    return np.stack([lo, hi]).astype(np.int64), f, np.stack(reads)


def _interpolate(c_lo: np.ndarray, c_hi: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Position covariance (n, 3, 3) between two depth nodes, from their (Pxx, Pxy, Pyy, Pzz)
    rows (n, 4): the variances log-linearly (a power law of the flight time is reproduced
    exactly), the horizontal correlation linearly, weight ``f`` of ``c_hi``; the other cross
    terms (unused) are zero."""
    out = np.zeros((f.size, 3, 3))
    for a, col in enumerate((0, 2, 3)):
        out[:, a, a] = np.exp((1.0 - f) * np.log(c_lo[:, col]) + f * np.log(c_hi[:, col]))
    rho = [c[:, 1] / np.sqrt(c[:, 0] * c[:, 2]) for c in (c_lo, c_hi)]
    out[:, 0, 1] = out[:, 1, 0] = ((1.0 - f) * rho[0] + f * rho[1]) * np.sqrt(out[:, 0, 0] * out[:, 1, 1])
    return out


def _node_series(su: model.FilterSetup, flight: tuple, k: np.ndarray, pitch_rad: np.ndarray, speed_mps: np.ndarray,
                 need: np.ndarray) -> list[np.ndarray]:
    """(Pxx, Pxy, Pyy, Pzz) after 0 .. >= need[i] steps of node i (depth ``DEPTH_NODE_RATIO**k[i]``
    m), from the cache, or run (the missing ones from the start, the too short ones resumed from
    their cached state: the same numbers; together, in parallel)."""
    keys = [(flight, int(k[i]), float(pitch_rad[i]), float(speed_mps[i])) for i in range(k.size)]
    with _NODES_LOCK:
        have = [_NODES.get(key) for key in keys]
        state = [_NODE_STATES.get(key) for key in keys]
    disk = store.folder()
    # on disk the key also holds DEPTH_NODE_RATIO: a node's depth is DEPTH_NODE_RATIO**k
    on_disk = [(*key, DEPTH_NODE_RATIO) for key in keys] if disk is not None else []
    if disk is not None:
        for i, key in enumerate(on_disk):
            if have[i] is None or have[i].shape[0] <= need[i]:
                stored = store.load(disk, key, fast.STATE_SIZE)
                if stored is not None and (have[i] is None or stored[0].shape[0] > have[i].shape[0]):
                    have[i], state[i] = stored
    todo = np.array([i for i, h in enumerate(have) if h is None or h.shape[0] <= need[i]], dtype=np.int64)
    if todo.size:
        start = np.zeros((todo.size, fast.STATE_SIZE))
        for row, i in enumerate(todo):
            if have[i] is not None and state[i] is not None:
                start[row] = state[i]
        runs, ends = fast.run_series(su, DEPTH_NODE_RATIO ** k[todo].astype(float), pitch_rad[todo],
                                     speed_mps[todo], need[todo], start)
        for row, (i, r) in enumerate(zip(todo, runs)):
            have[i] = r if not start[row, 0] else np.concatenate([have[i], r[1:]])
            state[i] = ends[row]
            if disk is not None:
                store.save(disk, on_disk[i], have[i], state[i])
    with _NODES_LOCK:
        for key, h, st in zip(keys, have, state):
            if h.nbytes <= NODE_CACHE_BYTES:
                _NODES[key], _NODE_STATES[key] = h, st
                _NODES.move_to_end(key)
        while sum(v.nbytes for v in _NODES.values()) > NODE_CACHE_BYTES:
            _NODE_STATES.pop(_NODES.popitem(last=False)[0], None)
    return have


def segment_ellipses(lengths_m, max_depths_m, *, pitch_deg, speed_mps, noise: UkfNoise = UkfNoise(),
                     pressure: bool = True) -> dict[str, np.ndarray]:
    """3-sigma dead-reckoning ellipse at the surfacing of each of n segments.

    The covariance is a deterministic function of the flight time, yo depth, pitch, speed and
    noise model (noise-free nominal measurements), and a filter run to time T passes through
    every shorter time. Segments are grouped by pitch (rounded to ``PITCH_RESOLUTION_DEG``) and
    speed (``SPEED_RESOLUTION_MPS``); a group flies its members' median pitch and speed (exactly
    theirs when they are equal, as with the replay's defaults). Within a group the filter runs
    only at the depth nodes ``DEPTH_NODE_RATIO**k`` (m) that bracket the segments' depths, each
    node once to the longest read it serves, the nodes in parallel. A segment reads both nodes at
    its own yo phase (the same number of half-yos, and the same time since the last depth update)
    and its position variances are interpolated log-linearly in log depth. The nodes' position
    covariance series are kept across calls (``NODE_CACHE_BYTES``): the replay calls once per
    mission, on nodes the missions share.

    Exactness, against one filter run per segment (:func:`dead_reckoning_ellipses`): semi-axes and
    3-sigma depth within 0.3 % for depths 3-200 m and lengths 100-7000 m (median < 1e-3;
    ``tests/ukf/test_api.py`` asserts < 1 %, ``bench/ukf.py`` prints it); a depth on a node is the
    exact filter. Flight times (length / the segment's own speed) are placed on the 0.2 s step
    grid. Members of a group whose pitch or speed differ within the rounding shift the yo phase of
    long segments: up to ~1 % on the 3-sigma depth, ~0.1 % on the semi-minor axis.

    Parameters
    ----------
    lengths_m : array_like, shape (n,)
        Horizontal through-water distance of each segment (m), >= 0; NaN, or more than
        ``MAX_WAYPOINT_RANGE_M``, gives NaN outputs.
    max_depths_m : array_like, shape (n,) or scalar
        Yo depth of each segment (m), > 0; NaN gives NaN outputs.
    pitch_deg, speed_mps : array_like, shape (n,) or scalar
        Pitch (deg) and horizontal speed (m/s).
    noise : UkfNoise
        Sensor and process noise model.
    pressure : bool
        Fuse the depth sensor.

    Returns
    -------
    dict of numpy.ndarray, shape (n,)
        ``semi_major_m``, ``semi_minor_m``, ``orientation_deg`` (major axis relative to the track
        direction, clockwise, [0, 180)), ``area_m2``, ``vertical_m`` (3-sigma depth, m).

    Raises
    ------
    ConfigError
        Negative lengths, non-positive depths or speeds, pitch outside (0, 90) deg.
    """
    length, depth, pitch, speed = np.broadcast_arrays(*(np.atleast_1d(np.asarray(a, dtype=float))
                                                        for a in (lengths_m, max_depths_m, pitch_deg, speed_mps)))
    keys = ("semi_major_m", "semi_minor_m", "orientation_deg", "area_m2", "vertical_m")
    out = {k: np.full(length.shape, np.nan) for k in keys}
    ok = np.isfinite(length) & np.isfinite(depth)
    if np.any(length[ok] < 0):
        raise ConfigError(f"ukf: segment lengths must be >= 0 m, got {length[ok][length[ok] < 0][:3].tolist()}")
    if not ok.all():
        log.info("ukf: %d of %d segment(s) lack a length or depth; their ellipse is NaN", (~ok).sum(), ok.size)
    too_long = ok & (length > MAX_WAYPOINT_RANGE_M)
    if too_long.any():
        log.warning("ukf: %d segment(s) longer than %.0f km (up to %.0f km) get a NaN ellipse", too_long.sum(),
                    MAX_WAYPOINT_RANGE_M / 1e3, length[too_long].max() / 1e3)
        ok &= ~too_long
    if not ok.any():
        return out
    model.check_geometry(depth[ok], pitch[ok], speed[ok], where="ukf segment_ellipses")
    su = model.setup(noise, max_depth_m=PAPER_MAX_DEPTH_M, pitch_deg=PAPER_PITCH_DEG, speed_mps=PAPER_SPEED_MPS, pressure=pressure)
    idx = np.flatnonzero(ok)
    steps = _steps(length[idx], speed[idx], su.dt_s)  # flight time from the segment's own speed
    flight = np.stack([np.round(pitch[idx] / PITCH_RESOLUTION_DEG), np.round(speed[idx] / SPEED_RESOLUTION_MPS)], 1)
    group = np.unique(flight, axis=0, return_inverse=True)[1].ravel()
    # a group flies its members' median pitch and speed (theirs exactly when all equal)
    g_pitch, g_speed = (np.array([np.median(a[idx][group == g]) for g in range(group.max() + 1)])
                        for a in (np.radians(pitch), speed))
    node, f, read = _node_reads(steps, depth[idx], su.pressure_every)  # (2, m), (m,), (2, m)
    nodes, which = np.unique(np.stack([np.tile(group, 2), node.ravel()], 1), axis=0, return_inverse=True)
    which, read = which.ravel(), read.ravel()
    need = np.zeros(nodes.shape[0], dtype=np.int64)
    np.maximum.at(need, which, read)
    series = _node_series(su, (noise, pressure), nodes[:, 1], g_pitch[nodes[:, 0]], g_speed[nodes[:, 0]], need)
    rows = np.empty((which.size, 4))
    for g, h in enumerate(series):
        m = which == g
        rows[m] = h[read[m]]
    cov = rows.reshape(2, idx.size, 4)
    for k, v in _summaries(_interpolate(cov[0], cov[1], f)).items():
        out[k][idx] = v
    return out


__all__ = ["Ellipse", "clear_node_cache", "dead_reckoning_ellipses", "node_store", "segment_ellipses", "PAPER_SPEED_MPS"]
