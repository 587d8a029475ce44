"""The aim point that makes a flight through a current field surface at W: a quasi-Newton
solver on the flight map, vectorised over segments (``docs/statistics.md``, "Aiming").

The unknowns of a segment are the through-water heading psi and the flight time T; the flight
map F(psi, T) is the surfacing position of :func:`pipeline.glider.flight._fly_enu` in the ENU frame
of L. The aim point is A = L + U T (sin psi, cos psi) (the glider dead-reckons to A). Each flight
warm-starts the track relaxation from the previous one (``PASSES`` passes), so the aim and the track
converge together. The iteration starts from the exact constant-current solution for the current at L and takes Newton
steps with the Jacobian of a constant mean current ``v = (F - U T d) / T`` (the mean current
the last flight saw); a step that does not reduce |F - W| is halved (line search). In a
uniform current the start is exact and one flight confirms it.

Outcomes per segment (``status``): ``converged`` (|F - W| < tolerance, track settled),
``no_solution`` (the mean current along the flight is at least as fast as the glider towards W:
no aim exists), ``beyond_max_dive`` (the flight would last longer than ``max_dive_s``),
``not_converged``; only converged segments get an aim point (NaN otherwise).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline import geo
from pipeline.ocean.base import OceanReader
from pipeline.glider.flight import _fly_enu, batches

STATUSES = ("converged", "no_solution", "beyond_max_dive", "not_converged", "invalid")
#: a line-search step is halved at most this often before it is taken anyway
_HALVINGS = 3
#: track relaxation passes per flight, warm-started from the previous flight's track
PASSES = 1


@dataclass(frozen=True)
class AimSolution:
    """Result of :func:`solve_aim` for n segments (ENU of L, m; s). ``pred_*`` is the surfacing
    of the last flight (the aim's when converged); ``flights`` counts the flights flown."""

    lat_deg: np.ndarray
    lon_deg: np.ndarray
    flight_time_s: np.ndarray
    pred_lat_deg: np.ndarray
    pred_lon_deg: np.ndarray
    miss_m: np.ndarray
    flights: np.ndarray
    inside: np.ndarray
    status: np.ndarray

    @property
    def converged(self) -> np.ndarray:
        return self.status == "converged"


def constant_current_aim(we, wn, vx, vy, speed_mps) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact aim through a constant current: T solves |W - v T| = U T; returns (heading_deg,
    T_s, solvable). Unsolvable where the current is at least as fast as the glider towards W."""
    we, wn, vx, vy, u = np.broadcast_arrays(*(np.asarray(x, float) for x in (we, wn, vx, vy, speed_mps)))
    a = u**2 - vx**2 - vy**2
    b = we * vx + wn * vy
    c = we**2 + wn**2
    disc = b**2 + a * c
    with np.errstate(invalid="ignore", divide="ignore"):
        root = np.sqrt(np.where(disc >= 0, disc, np.nan))
        # the positive root of a T^2 + 2 b T - c = 0, in the form stable for a -> 0
        t = np.where(b + root > 0, c / (b + root), np.nan)
    t = np.where(c == 0, 0.0, t)
    ok = np.isfinite(t) & (t >= 0)
    heading = np.degrees(np.arctan2(we - vx * t, wn - vy * t))
    return heading, np.where(ok, t, np.nan), ok


def _store(drift: np.ndarray, idx: np.ndarray, new: np.ndarray) -> np.ndarray:
    """Write the rows ``idx`` of ``drift`` (n, K) from ``new`` (len(idx), k); columns beyond
    either width hold the row's last value."""
    k = new.shape[1]
    if k > drift.shape[1]:
        drift = np.concatenate([drift, np.repeat(drift[:, -1:], k - drift.shape[1], axis=1)], axis=1)
    drift[idx, :k] = new
    drift[idx, k:] = new[:, -1:]
    return drift


def solve_aim(start_lat_deg, start_lon_deg, wpt_lat_deg, wpt_lon_deg, start_ns, field: OceanReader, *, speed_mps,
              pitch_deg, max_depth_m, time_step_s: float, tolerance_m: float = 1.0, max_flights: int = 10,
              max_dive_s: float = 86400.0, bias_east_mps=0.0, bias_north_mps=0.0) -> AimSolution:
    """Aim points through ``field`` for n segments (see the module docstring).

    Parameters
    ----------
    start_lat_deg, start_lon_deg, wpt_lat_deg, wpt_lon_deg : array_like, shape (n,)
        L and W (deg).
    start_ns : array_like of datetime64[ns], shape (n,)
        Dive times (UTC).
    field : OceanReader
        The current forecast the glider is aimed through.
    speed_mps, pitch_deg, max_depth_m : array_like, shape (n,)
        Through-water speed U (m/s), yo pitch (deg), yo depth (m).
    time_step_s : float
        Flight integration step (s).
    tolerance_m : float
        |F(A) - W| below which an aim is converged (m).
    max_flights : int
        Flights per segment at most.
    max_dive_s : float
        Longest flight a glider may take (s).
    bias_east_mps, bias_north_mps : array_like, shape (n,)
        A constant current added to the field for each segment (m/s).
    """
    lat0, lon0, wlat, wlon, u, pitch, depth = np.broadcast_arrays(*(np.atleast_1d(np.asarray(x, float)) for x in (
        start_lat_deg, start_lon_deg, wpt_lat_deg, wpt_lon_deg, speed_mps, pitch_deg, max_depth_m)))
    n = lat0.size
    t0 = np.broadcast_to(np.atleast_1d(np.asarray(start_ns, dtype="datetime64[ns]")), (n,))
    bias_e = np.broadcast_to(np.asarray(bias_east_mps, float), (n,)).copy()
    bias_n = np.broadcast_to(np.asarray(bias_north_mps, float), (n,)).copy()
    status = np.full(n, "invalid", dtype=object)
    ok = np.isfinite(lat0) & np.isfinite(lon0) & np.isfinite(wlat) & np.isfinite(wlon) & ~np.isnat(t0) & (u > 0)
    we, wn = np.full(n, np.nan), np.full(n, np.nan)
    we[ok], wn[ok] = geo.enu(lat0[ok], lon0[ok], wlat[ok], wlon[ok])
    # start: the exact constant-current aim for the current at L (mid yo depth), else straight at W
    v0 = field.sample(t0[ok], lat0[ok], lon0[ok], 0.5 * depth[ok]) if ok.any() else None
    vx, vy = np.zeros(n), np.zeros(n)
    if v0 is not None:
        vx[ok] = np.where(np.isfinite(v0.u_east_mps), v0.u_east_mps, 0.0) + bias_e[ok]
        vy[ok] = np.where(np.isfinite(v0.v_north_mps), v0.v_north_mps, 0.0) + bias_n[ok]
    psi_deg, t_s, solvable = constant_current_aim(we, wn, vx, vy, u)
    psi = np.radians(np.where(solvable, psi_deg, np.degrees(np.arctan2(we, wn))))
    t_s = np.where(solvable, t_s, np.hypot(we, wn) / u)
    t_s = np.where(np.isfinite(t_s), np.minimum(t_s, max_dive_s), np.nan)
    status[ok] = "not_converged"
    fe, fn, miss = np.full(n, np.nan), np.full(n, np.nan), np.full(n, np.nan)
    inside = np.zeros(n, bool)
    flights = np.zeros(n, np.int32)
    prev = {"psi": psi.copy(), "t": t_s.copy(), "re": np.full(n, np.nan), "rn": np.full(n, np.nan)}
    halvings = np.zeros(n, np.int32)
    # each flight warm-starts its track relaxation from the previous flight's drift (one pass):
    # the aim and the track converge together, one ocean sample pass per flight
    drift_e, drift_n = np.zeros((n, 1)), np.zeros((n, 1))
    active = ok.copy()
    for _ in range(max_flights):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        steady = np.zeros(n, bool)
        for sub in batches(t_s[idx]):
            b = idx[sub]
            east, north, _, _, _, _, grid, ins, conv, new_drift = _fly_enu(
                lat0[b], lon0[b], np.degrees(psi[b]), t_s[b], t0[b], field, u[b], pitch[b], depth[b], time_step_s,
                drift_guess=(drift_e[b], drift_n[b]), max_passes=PASSES, track_tolerance_m=tolerance_m,
                bias=(bias_e[b], bias_n[b]))
            drift_e, drift_n = _store(drift_e, b, new_drift[0]), _store(drift_n, b, new_drift[1])
            rows = np.arange(b.size)
            fe[b], fn[b] = east[rows, grid.last], north[rows, grid.last]
            inside[b], steady[b] = ins, conv
        flights[idx] += 1
        re, rn = fe[idx] - we[idx], fn[idx] - wn[idx]
        r = np.hypot(re, rn)
        # line search: a step that made |F - W| worse is halved and flown again
        worse = np.isfinite(prev["re"][idx]) & (r > np.hypot(prev["re"][idx], prev["rn"][idx])) \
            & (halvings[idx] < _HALVINGS)
        back = idx[worse]
        psi[back] = 0.5 * (psi[back] + prev["psi"][back])
        t_s[back] = 0.5 * (t_s[back] + prev["t"][back])
        halvings[back] += 1
        go = idx[~worse]
        re, rn, r = re[~worse], rn[~worse], r[~worse]
        miss[go] = r
        done = (r < tolerance_m) & steady[go]
        status[go[done]] = "converged"
        # the constant mean current the flight saw, and the aim it would give
        d_e, d_n = np.sin(psi[go]), np.cos(psi[go])
        with np.errstate(invalid="ignore", divide="ignore"):
            ve = (fe[go] - u[go] * t_s[go] * d_e) / t_s[go]
            vn = (fn[go] - u[go] * t_s[go] * d_n) / t_s[go]
        _, _, can = constant_current_aim(we[go], wn[go], ve, vn, u[go])
        hopeless = ~done & ~can & (flights[go] >= 2)
        status[go[hopeless]] = "no_solution"
        # Jacobian of the flight map for the mean current the flight saw: dF/dpsi = U T (cos, -sin),
        # dF/dT = U (sin, cos) + v (quasi-Newton: v is taken constant)
        j = np.stack([np.stack([u[go] * t_s[go] * d_n, u[go] * d_e + ve], -1),
                      np.stack([-u[go] * t_s[go] * d_e, u[go] * d_n + vn], -1)], -2)
        prev["psi"][go], prev["t"][go], prev["re"][go], prev["rn"][go] = psi[go], t_s[go], re, rn
        halvings[go] = 0
        det = j[:, 0, 0] * j[:, 1, 1] - j[:, 0, 1] * j[:, 1, 0]
        singular = ~(np.abs(det) > 1e-12)
        with np.errstate(invalid="ignore", divide="ignore"):  # step = -J^-1 r, 2 x 2 by hand
            psi[go] = psi[go] - (j[:, 1, 1] * re - j[:, 0, 1] * rn) / det
            t_s[go] = t_s[go] - (-j[:, 1, 0] * re + j[:, 0, 0] * rn) / det
        stuck = ~done & ~hopeless & (singular | ~np.isfinite(psi[go]) | ~np.isfinite(t_s[go]))
        psi[go[stuck]], t_s[go[stuck]] = prev["psi"][go[stuck]], prev["t"][go[stuck]]
        beyond = ~done & (t_s[go] > max_dive_s)
        status[go[beyond & (status[go] == "not_converged")]] = "beyond_max_dive"
        t_s[go] = np.clip(t_s[go], time_step_s, max_dive_s)
        active[go[done | hopeless | beyond | stuck]] = False
    # an aim only where the solver converged (a flight time past max_dive_s is no aim either)
    good = status == "converged"
    late = good & (t_s > max_dive_s)
    status[late], good = "beyond_max_dive", good & ~late
    # A is the aim flown last: prev holds the (psi, T) of the converged flight
    ae = np.where(good, u * prev["t"] * np.sin(prev["psi"]), np.nan)
    an = np.where(good, u * prev["t"] * np.cos(prev["psi"]), np.nan)
    lat, lon = np.full(n, np.nan), np.full(n, np.nan)
    plat, plon = np.full(n, np.nan), np.full(n, np.nan)
    if good.any():
        lat[good], lon[good] = geo.offset(lat0[good], lon0[good], ae[good], an[good])
    flown = ok & np.isfinite(fe)
    if flown.any():
        plat[flown], plon[flown] = geo.offset(lat0[flown], lon0[flown], fe[flown], fn[flown])
    return AimSolution(lat, lon, np.where(good, prev["t"], np.nan), plat, plon, miss, flights, inside, status)


__all__ = ["STATUSES", "AimSolution", "constant_current_aim", "solve_aim"]
