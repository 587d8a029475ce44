"""The virtual glider: flies missions through the truth currents and navigates like a Slocum.

Per surfacing i of a mission (all missions of a batch advance together, vectorised; the loop is
over surfacings, never over time samples):

1. arrival at the surface at the true position P_i; it drifts with the surface current for
   ``gps_acquire_s`` and gets its GPS fix L_i (noise, DDMM.MMM resolution), the one its surface
   dialog prints;
2. the Slocum current estimate v_i = (L_i - DR_i) / T_{i-1}, DR_i being where it believes it is
   (the dead-reckoned aim point A_{i-1}) and T_{i-1} its time underwater: it lumps the
   dead-reckoning error into the current, the paper's point (v_0 = 0, no estimate yet);
3. it aims from L_i at the next waypoint W_i: on board A = W - v T
   (:func:`pipeline.glider.onboard.aim_glider`) or with the ocean model
   (:func:`pipeline.glider.solver.solve_aim`, from the fix time);
4. it drifts for ``surface_time_s`` more and dives on the bearing L -> A for T = |A - L| / U
   (its dead reckoning ends at A; at most ``max_dive_s``, after which it surfaces short of A and
   keeps the waypoint, like the Slocum's no-comms surfacing) while it truly flies through the water with the heading and
   speed that include its dead-reckoning error (:mod:`pipeline.sim.noise`), from its true
   drifted position, through the truth field (:func:`pipeline.glider.flight.fly`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import get_args

import numpy as np
import pandas as pd

from pipeline import geo
from pipeline.config import ReplayParams, UkfNoise
from pipeline.errors import ConfigError
from pipeline.ocean.base import OceanReader
from pipeline.glider.flight import fly
from pipeline.glider.onboard import aim_glider
from pipeline.glider.solver import solve_aim
from pipeline.sim.noise import WAYPOINT_DECIMALS, dr_error_enu_m, dr_error_sigma_m, gps_fix, quantize_deg
from pipeline.sim.scenario import GliderSettings, MissionSpec, Scenario
from pipeline.types import AimMethod, OnboardForm


@dataclass(frozen=True)
class Run:
    """One mission flown by one virtual glider."""

    glider: str
    glider_index: int
    mission_index: int
    mission_id: str
    spec: MissionSpec
    settings: GliderSettings
    aim: AimMethod


def mission_id(glider: str, spec: MissionSpec, index: int) -> str:
    """Slocum mission id ``<glider>-<year>-<yday>-<n>`` of the mission's start."""
    day = pd.Timestamp(spec.start_utc)
    return f"{glider}-{day.year}-{day.day_of_year - 1:03d}-{index}"


def runs_of(scenario: Scenario, aim: AimMethod | None = None) -> list[Run]:
    """Every mission of every glider of ``scenario`` (``aim`` overrides the gliders' setting)."""
    return [Run(g.name, gi, mi, mission_id(g.name, m, mi), m, g.settings, aim or g.settings.aim)
            for gi, g in enumerate(scenario.gliders) for mi, m in enumerate(g.missions)]


def _draws(seed: int, run: Run) -> tuple[np.ndarray, np.ndarray]:
    """Standard-normal draws of one mission: GPS (n+1, 2 axes), DR (n+1, 2 body axes). They
    depend on the seed, glider and mission only, so twin gliders share them."""
    rng = np.random.default_rng([seed, run.glider_index, run.mission_index])
    n = run.spec.n_segments + 1
    return rng.standard_normal((n, 2)), rng.standard_normal((n, 2))


def _drift(lat, lon, t_ns, duration_s, truth: OceanReader) -> tuple[np.ndarray, np.ndarray]:
    """Position after drifting ``duration_s`` with the surface current (midpoint rule)."""
    s0 = truth.sample(t_ns, lat, lon, np.zeros_like(lat))
    mid_lat, mid_lon = geo.offset(lat, lon, 0.5 * duration_s * s0.u_east_mps, 0.5 * duration_s * s0.v_north_mps)
    mid_t = t_ns + np.rint(0.5 * duration_s * 1e9).astype("timedelta64[ns]")
    s = truth.sample(mid_t, mid_lat, mid_lon, np.zeros_like(lat))
    return geo.offset(lat, lon, duration_s * s.u_east_mps, duration_s * s.v_north_mps)


def _ms(t: np.ndarray) -> np.ndarray:
    """Times rounded to the millisecond (the resolution of the dialog's 'N.NNN secs ago')."""
    return t.astype("datetime64[ms]").astype("datetime64[ns]") + np.where(
        (t - t.astype("datetime64[ms]").astype("datetime64[ns]")) >= np.timedelta64(500_000, "ns"),
        np.timedelta64(1, "ms"), np.timedelta64(0, "ms")).astype("timedelta64[ns]")


def _col(runs: list[Run], attr: str) -> np.ndarray:
    return np.array([getattr(r.settings, attr) for r in runs])


def fly_missions(runs: list[Run], truth: OceanReader, model: OceanReader, seed: int,
                 noise: UkfNoise = UkfNoise(), *, model_error_mps: float = float("nan")) -> pd.DataFrame:
    """Fly ``runs`` (vectorised across runs) and return the truth table, one row per surfacing.

    Parameters
    ----------
    runs : list of Run
        Missions to fly; each starts at its spec's start time and position.
    truth : OceanReader
        The currents the gliders really fly through.
    model : OceanReader
        The ocean model the ocean-aiming gliders aim with.
    seed : int
        Seed of the GPS and dead-reckoning draws.
    noise : UkfNoise
        Noise model of the dead reckoning.
    model_error_mps : float
        Recorded in the table (the RMS of truth - model).

    Returns
    -------
    pandas.DataFrame
        Columns of :data:`pipeline.schema.TRUTH`, ordered by run and surfacing.
    """
    slocum = np.array([r.settings.flight_model == "slocum" for r in runs])
    if slocum.any():
        from pipeline.sim.forecast import FORECAST_AIMS, fly_in_waves
        from pipeline.sim.slocum import fly_slocum  # it uses this module's surface helpers

        plain = [r for r, s in zip(runs, slocum) if s and r.aim not in FORECAST_AIMS]
        causal = [r for r, s in zip(runs, slocum) if s and r.aim in FORECAST_AIMS]
        parts = [fly_slocum(plain, truth, model, seed, model_error_mps)] if plain else []
        if causal:  # forecasts from earlier dives: the missions flown in chronological waves
            parts.append(fly_in_waves(causal, lambda wave, history: fly_slocum(
                wave, truth, model, seed, model_error_mps, history,
                stream=(0xFC, wave[0].glider_index, wave[0].mission_index))))
        if not slocum.all():
            parts.append(fly_missions([r for r, s in zip(runs, slocum) if not s], truth, model, seed, noise,
                                      model_error_mps=model_error_mps))
        return pd.concat(parts, ignore_index=True)
    other = sorted({r.aim for r in runs} - {"glider", "ocean"})
    if other:
        raise ConfigError(f"simulator: aim {other} needs flight_model = 'slocum' (the kinematic truth aims "
                          "'glider' or 'ocean')")
    n = len(runs)
    speed, pitch, depth = _col(runs, "speed_mps"), _col(runs, "pitch_deg"), _col(runs, "max_depth_m")
    acquire, stay = _col(runs, "gps_acquire_s"), _col(runs, "surface_time_s")
    gps_sigma, dr_scale, pressure = _col(runs, "gps_noise_m"), _col(runs, "dr_noise_scale"), _col(runs, "dr_pressure")
    step_s = float(min(r.settings.time_step_s for r in runs))
    draws = [_draws(seed, r) for r in runs]
    n_surf = np.array([r.spec.n_segments + 1 for r in runs])
    wpts = [np.array(r.spec.waypoints_deg) for r in runs]
    wpts = [np.stack([quantize_deg(w[:, 0], WAYPOINT_DECIMALS), quantize_deg(w[:, 1], WAYPOINT_DECIMALS)], 1) for w in wpts]
    ocean_aim = np.array([r.aim == "ocean" for r in runs])

    t_arr = np.array([r.spec.start_utc for r in runs], dtype="datetime64[ns]")
    p_lat = np.array([r.spec.start_lat_deg for r in runs])
    p_lon = np.array([r.spec.start_lon_deg for r in runs])
    dr_lat, dr_lon = np.full(n, np.nan), np.full(n, np.nan)
    dive_s = np.full(n, np.nan)
    prev_w = np.full((n, 2), np.nan)
    prev_len = np.full(n, np.nan)
    wpt_index = np.zeros(n, dtype=int)
    timed_out = np.zeros(n, dtype=bool)
    max_dive = _col(runs, "max_dive_s")
    rows: list[dict[str, np.ndarray]] = []
    for i in range(int(n_surf.max())):
        act = np.nonzero(n_surf > i)[0]
        z_gps = np.stack([draws[k][0][i] for k in act])
        z_dr = np.stack([draws[k][1][i] for k in act])
        t_l = _ms(t_arr[act] + np.rint(acquire[act] * 1e9).astype("timedelta64[ns]"))
        f_true = _drift(p_lat[act], p_lon[act], t_arr[act], acquire[act], truth)
        l_lat, l_lon = gps_fix(*f_true, z_gps[:, 0], z_gps[:, 1], gps_sigma[act])
        if i == 0:
            vx, vy = np.zeros(act.size), np.zeros(act.size)
        else:
            de, dn = geo.enu(dr_lat[act], dr_lon[act], l_lat, l_lon)
            vx, vy = de / dive_s[act], dn / dive_s[act]
        t_dive0 = _ms(t_l + np.rint(stay[act] * 1e9).astype("timedelta64[ns]"))
        l_true = _drift(*f_true, t_l, stay[act], truth)
        w = np.stack([wpts[k][wpt_index[k] % len(wpts[k])] for k in act])
        corr = np.array([runs[k].settings.current_correction for k in act])
        ag_lat, ag_lon = np.empty(act.size), np.empty(act.size)
        for form in get_args(OnboardForm):
            sel = np.array([runs[k].settings.onboard_form == form for k in act])
            if sel.any():
                ag_lat[sel], ag_lon[sel] = aim_glider(l_lat[sel], l_lon[sel], w[sel, 0], w[sel, 1], vx[sel], vy[sel],
                                                      speed_mps=speed[act][sel], form=form, correction=corr[sel])
        ao_lat, ao_lon = np.full(act.size, np.nan), np.full(act.size, np.nan)
        oc = ocean_aim[act]
        if oc.any():
            k = act[oc]
            res = solve_aim(l_lat[oc], l_lon[oc], w[oc, 0], w[oc, 1], t_l[oc], model, speed_mps=speed[k],
                            pitch_deg=pitch[k], max_depth_m=depth[k], time_step_s=step_s,
                            tolerance_m=ReplayParams().tolerance_m, max_flights=ReplayParams().max_iterations,
                            max_dive_s=float(max_dive[k].max()))
            ao_lat[oc], ao_lon[oc] = res.lat_deg, res.lon_deg
        # where the model gives no aim (no solution, too long a flight) the glider aims on board
        use_ocean = oc & np.isfinite(ao_lat)
        a_lat, a_lon = np.where(use_ocean, ao_lat, ag_lat), np.where(use_ocean, ao_lon, ag_lon)
        rng_m, heading = geo.inverse(l_lat, l_lon, a_lat, a_lon)
        t_dive = np.minimum(rng_m / speed[act], max_dive[act])
        reach = rng_m / speed[act] <= max_dive[act]
        fwd_sd, lat_sd = dr_error_sigma_m(t_dive, speed[act], noise, pressure=pressure[act])
        e_e, e_n = dr_error_enu_m(heading, z_dr[:, 0] * fwd_sd * dr_scale[act], z_dr[:, 1] * lat_sd * dr_scale[act])
        err_true = geo.inverse(p_lat[act], p_lon[act], prev_w[act, 0], prev_w[act, 1])[0]
        rows.append(dict(
            run=act, surfacing_id=np.full(act.size, i), arrive_time_utc=t_arr[act],
            because=np.where(i == 0, "start", np.where(timed_out[act], "max_dive_time", "waypoint")),
            true_lat_deg=p_lat[act], true_lon_deg=p_lon[act], dr_lat_deg=dr_lat[act], dr_lon_deg=dr_lon[act],
            fix_time_utc=t_l, fix_lat_deg=l_lat, fix_lon_deg=l_lon, true_fix_lat_deg=f_true[0],
            true_fix_lon_deg=f_true[1], dive_time_utc=t_dive0, true_dive_lat_deg=l_true[0], true_dive_lon_deg=l_true[1],
            water_vx_mps=vx, water_vy_mps=vy, prev_wpt_lat_deg=prev_w[act, 0], prev_wpt_lon_deg=prev_w[act, 1],
            segment_length_m=prev_len[act], surfacing_error_m=err_true,
            wpt_lat_deg=w[:, 0], wpt_lon_deg=w[:, 1], aim_glider_lat_deg=ag_lat, aim_glider_lon_deg=ag_lon,
            aim_ocean_lat_deg=ao_lat, aim_ocean_lon_deg=ao_lon, aim_lat_deg=a_lat, aim_lon_deg=a_lon,
            heading_deg=heading, dive_duration_s=t_dive, dr_error_east_m=e_e, dr_error_north_m=e_n,
            heading_residual_rms_deg=np.full(act.size, np.nan), first_fix_water_vx_mps=vx, first_fix_water_vy_mps=vy, avg_speed_mps=speed[act],
            true_speed_mps=np.hypot(speed[act] * np.sin(np.deg2rad(heading)) + e_e / t_dive,
                                    speed[act] * np.cos(np.deg2rad(heading)) + e_n / t_dive)))
        # the dive (not after a mission's last surfacing)
        go = n_surf[act] > i + 1
        if not go.any():
            continue
        k = act[go]
        h = np.deg2rad(heading[go])
        ve = speed[k] * np.sin(h) + e_e[go] / t_dive[go]
        vn = speed[k] * np.cos(h) + e_n[go] / t_dive[go]
        flight = fly(l_true[0][go], l_true[1][go], np.rad2deg(np.arctan2(ve, vn)), t_dive[go], t_dive0[go], truth,
                     speed_mps=np.hypot(ve, vn), pitch_deg=pitch[k], max_depth_m=depth[k], time_step_s=step_s)
        if not flight.inside.all():
            bad = [runs[j].mission_id for j in k[~flight.inside]]
            raise ConfigError(f"simulator: missions {bad} left the truth ocean field on dive {i}; "
                              "move their waypoints inside the ocean model's water")
        p_lat[k], p_lon[k] = flight.end_lat_deg, flight.end_lon_deg
        t_arr[k] = t_dive0[go] + np.rint(t_dive[go] * 1e9).astype("timedelta64[ns]")
        dr_lat[k], dr_lon[k] = geo.forward(l_lat[go], l_lon[go], heading[go], speed[k] * t_dive[go])
        timed_out[k] = ~reach[go]
        wpt_index[k] += reach[go]  # a dive cut short by max_dive_s keeps its waypoint
        dive_s[k] = t_dive[go]
        prev_w[k] = w[go]
        prev_len[k] = geo.inverse(l_lat[go], l_lon[go], w[go, 0], w[go, 1])[0]
    return _table(runs, rows, model_error_mps, seed)


def _table(runs: list[Run], rows: list[dict[str, np.ndarray]], model_error_mps: float, seed: int) -> pd.DataFrame:
    df = pd.DataFrame({k: np.concatenate([r[k] for r in rows]) for k in rows[0]})
    idx = df.pop("run").to_numpy()
    df.insert(0, "glider", np.array([r.glider for r in runs], dtype=object)[idx])
    df.insert(1, "mission", np.array([r.mission_id for r in runs], dtype=object)[idx])
    df.insert(2, "aim_method", np.array([r.aim for r in runs], dtype=object)[idx])
    df.insert(3, "model_error_mps", float(model_error_mps))
    df.insert(4, "seed", np.int64(seed))
    df["surfacing_id"] = df["surfacing_id"].astype(np.int32)
    for c in ("arrive_time_utc", "fix_time_utc", "dive_time_utc"):
        df[c] = pd.to_datetime(df[c], utc=True)
    order = np.lexsort((df["surfacing_id"].to_numpy(), idx))
    return df.iloc[order].reset_index(drop=True)
