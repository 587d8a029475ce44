"""The truth glider: hydrodynamic flight (:mod:`pipeline.sim.hydro`) navigated by the Slocum
firmware, with its sensors' errors (``flight_model = "slocum"``, the default).

All missions of a batch advance together, vectorised over gliders; dives are stepped in time
(``time_step_s``) because the firmware steers from its own dead reckoning. Per surfacing i:

1. on arrival at the true position P_i it drifts with the surface current for ``gps_acquire_s``
   and gets its first fix L_i (GPS noise, DDMM.MMM); the 2 -> 3 current update is
   ``(L_i - DR_i) / T`` with DR_i its water-only dead reckoning and T its time under water;
2. the post-fix ``POSTFIX_S`` later (a second fix) gives the 3 -> 4 update, ``(F_i - DR_i) / (t_F -
   t_dive)``, the current in force for the next dive (the dialog prints it);
3. it dives at the end of ``surface_time_s`` with ``m_avg_speed`` = the mean dead-reckoned
   speed of the dive before (``speed_mps`` at the mission start). Under water the heading
   controller (:func:`pipeline.glider.steering.commanded_heading_deg`) recomputes ``c_heading``
   every step from the dead-reckoned position for the goal (W; for the other methods their aim
   point A, correction off: the model's (``ocean``), the model's plus the recent bias
   (``hybrid``), the exact constant-current aim with the current in force (``persistence``), with
   the causal tidal fit or fleet analysis of the dives known before this one (``tidal``,
   ``fleet``: :mod:`pipeline.sim.forecast`, the replay's own functions), with the true
   depth-mean current at the dive (``oracle``); where a method has no aim yet, W with the
   correction on, as the firmware). The glider holds the *measured* heading at
   ``c_heading``: the true heading differs by the compass bias and its heading-dependent
   deviation (fixed per glider) and the white heading noise (``heading_noise_deg``, the paper's
   1 deg RMS); the autopilot holds it only up to a control error, an AR(1) process of RMS
   ``steer_rms_deg`` and time constant ``steer_tau_s`` (m_heading - c_heading under water is
   10.8 deg RMS on comet-2016 and 12.3 deg on modena-2015), which the DR sees (it is in the
   measured heading) and the controller corrects;
4. it yos between ``CLIMB_TO_M`` and ``max_depth_m`` with a pitch drawn per yo (``pitch_sd_deg``)
   and the steady angle of attack plus a per-yo perturbation (``aoa_sd_deg``); each inflection
   takes ``inflection_s`` without gliding; the buoyancy, pitch and drag give u and w;
5. its dead reckoning integrates the measured heading with the speed the firmware derives from
   the measured depth rate (depth noise ``depth_noise_m``) and the measured pitch, assuming the
   nominal angle of attack, plus the current in force when the correction is on;
6. it surfaces (climbing from where it is) when the dead-reckoned position comes within
   ``arrival_radius_m`` of the goal or passes it (``Because: Hit a waypoint``; it takes the next
   waypoint), or after ``max_dive_s`` under water (``no comms``; it keeps the waypoint).

``dr_noise_scale`` scales every sensor error (0: perfect sensors, the hydrodynamics remain).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from pipeline import geo
from pipeline.config import ReplayParams
from pipeline.errors import ConfigError
from pipeline.glider.onboard import aim_glider
from pipeline.glider.solver import constant_current_aim, solve_aim
from pipeline.glider.steering import commanded_heading_deg
from pipeline.ocean.base import OceanReader
from pipeline.sim import hydro
from pipeline.sim.forecast import FORECAST_AIMS, forecast_currents, known_rows, segments
from pipeline.sim.noise import WAYPOINT_DECIMALS, gps_fix, quantize_deg

#: the yo turns at the top here (m; the .mi's c_target_depth)
CLIMB_TO_M = 3.0
#: the post-fix (3 -> 4 current update) this long after the first fix, at most the surface stay (s)
POSTFIX_S = 60.0
#: a goal counts as passed when the DR range grows while it is within this (m)
PASS_RANGE_M = 60.0
#: the truth current is sampled this often and held in between (s): the glider moves ~30 m
CURRENT_EVERY_S = 120.0


def _ns(seconds) -> np.ndarray:
    return np.rint(np.asarray(seconds, float) * 1e9).astype("timedelta64[ns]")


def compass(seed: int, glider_index: np.ndarray, bias_sd_deg, deviation_deg) -> np.ndarray:
    """Per glider the compass coefficients (bias, a1, b1, a2, b2) in deg of its error
    ``bias + a1 sin h + b1 cos h + a2 sin 2h + b2 cos 2h`` (RMS of the harmonic part over
    headings = ``deviation_deg`` in expectation)."""
    out = np.empty((len(glider_index), 5))
    for k, g in enumerate(glider_index):
        z = np.random.default_rng([seed, int(g), 0xC0]).standard_normal(5)
        out[k, 0] = z[0] * bias_sd_deg[k]
        out[k, 1:] = z[1:] * deviation_deg[k] / np.sqrt(2.0)
    return out


def compass_error_deg(coef: np.ndarray, heading_deg) -> np.ndarray:
    """Compass error (deg) at true heading ``heading_deg`` for coefficients of :func:`compass`."""
    h = np.deg2rad(np.asarray(heading_deg, float))
    return coef[:, 0] + coef[:, 1] * np.sin(h) + coef[:, 2] * np.cos(h) + coef[:, 3] * np.sin(2 * h) + coef[:, 4] * np.cos(2 * h)


class _Dive:
    """State of the dives of m gliders, stepped together (plane of each dive's start fix L)."""

    def __init__(self, s, n: int):
        self.s = s  # per-glider settings arrays (dict of numpy arrays, length n)
        self.dx, self.dy = np.zeros(n), np.zeros(n)      # firmware DR (what it steers and reports)
        self.wx, self.wy = np.zeros(n), np.zeros(n)      # water-only DR (what the current estimate uses)
        self.z, self.zm = np.zeros(n), np.zeros(n)       # true and measured depth
        self.climb = np.zeros(n, bool)
        self.surfacing = np.zeros(n, bool)
        self.done = np.zeros(n, bool)
        self.hit = np.zeros(n, bool)
        self.t_uw = np.zeros(n)
        self.infl = np.zeros(n)
        self.r_prev = np.full(n, np.inf)
        self.udr_sum, self.glide_s = np.zeros(n), np.zeros(n)
        self.u_sum = np.zeros(n)
        self.pitch = np.zeros(n)
        self.steer = np.zeros(n)                          # heading control error (deg), AR(1)
        self.res2_sum = np.zeros(n)                       # sum of (measured - commanded heading)^2 dt
        self.alpha = np.zeros(n)


def _new_yo(st: _Dive, sel: np.ndarray, rng, hp: hydro.HydroParams) -> None:
    s = st.s
    z = rng.standard_normal((sel.size, 2))
    pitch = np.deg2rad(s["pitch_deg"][sel] + z[:, 0] * s["pitch_sd_deg"][sel])
    st.pitch[sel] = pitch
    st.alpha[sel] = hydro.angle_of_attack_rad(pitch, hp) + np.deg2rad(z[:, 1] * s["aoa_sd_deg"][sel])


def fly_dives(st: _Dive, t0_ns, lat0, lon0, goal_x, goal_y, vcx, vcy, avg_speed, corr, coef, truth: OceanReader,
              rng, dt: float, hp: hydro.HydroParams, names: list[str]):
    """Step the dives of ``st`` (all start at the surface at true (lat0, lon0), time ``t0_ns``)
    until every glider is back at the surface. Returns the true end positions and times."""
    s = st.s
    n = lat0.size
    tx, ty, t = np.zeros(n), np.zeros(n), t0_ns.copy()   # true position, plane of the true dive start
    ce, cn = np.zeros(n), np.zeros(n)
    every = max(int(round(CURRENT_EVERY_S / dt)), 1)
    step = 0
    _new_yo(st, np.arange(n), rng, hp)
    st.steer[:] = rng.standard_normal(n) * s["steer_rms_deg"]
    phi = np.exp(-dt / s["steer_tau_s"])
    alpha_nom = hydro.angle_of_attack_rad(np.deg2rad(s["pitch_deg"]), hp)
    scale = s["dr_noise_scale"]
    while not st.done.all():
        k = np.nonzero(~st.done)[0]
        c = commanded_heading_deg(st.dx[k], st.dy[k], goal_x[k], goal_y[k], vcx[k], vcy[k], avg_speed[k], corr[k])
        noise = rng.standard_normal((k.size, 3))
        # the autopilot holds the measured heading at c up to its control error (AR(1)); the
        # true heading is the measured one less the compass error and the compass noise
        st.steer[k] = phi[k] * st.steer[k] + np.sqrt(1 - phi[k] ** 2) * s["steer_rms_deg"][k] * noise[:, 2]
        h_meas = c + st.steer[k]
        h_true = h_meas - scale[k] * compass_error_deg(coef[k], c) - noise[:, 0] * s["heading_noise_deg"][k] * scale[k]
        st.res2_sum[k] += st.steer[k] ** 2 * dt
        gliding = st.infl[k] <= 0
        u, w = hydro.steady_velocity_mps(st.pitch[k], st.alpha[k], st.z[k], st.climb[k], hp)
        u, w = np.where(gliding, u, 0.0), np.where(gliding, w, 0.0)
        if step % every == 0:
            cur = truth.sample(t[k], *geo.offset(lat0[k], lon0[k], tx[k], ty[k]), st.z[k])
            if not np.isfinite(cur.u_east_mps).all():
                bad = sorted({names[j] for j in k[~np.isfinite(cur.u_east_mps)]})
                raise ConfigError(f"simulator: missions {bad} left the truth ocean field; "
                                  "move their waypoints inside the ocean model's water")
            ce[k], cn[k] = cur.u_east_mps, cur.v_north_mps
        step += 1
        hr = np.deg2rad(h_true)
        tx[k] += (u * np.sin(hr) + ce[k]) * dt
        ty[k] += (u * np.cos(hr) + cn[k]) * dt
        dz = np.where(st.climb[k], -w, w) * dt
        st.z[k] = st.z[k] + dz
        zm = st.z[k] + noise[:, 1] * s["depth_noise_m"][k] * scale[k]
        w_meas = np.abs(zm - st.zm[k]) / dt
        st.zm[k] = zm
        u_dr = np.where(gliding, w_meas / np.tan(np.abs(st.pitch[k]) + alpha_nom[k]), 0.0)
        hm = np.deg2rad(h_meas)
        st.wx[k] += u_dr * np.sin(hm) * dt
        st.wy[k] += u_dr * np.cos(hm) * dt
        st.dx[k] += (u_dr * np.sin(hm) + np.where(corr[k], vcx[k], 0.0)) * dt
        st.dy[k] += (u_dr * np.cos(hm) + np.where(corr[k], vcy[k], 0.0)) * dt
        st.udr_sum[k] += u_dr * dt
        st.u_sum[k] += u * dt
        st.glide_s[k] += np.where(gliding, dt, 0.0)
        st.infl[k] -= dt
        st.t_uw[k] += dt
        t[k] = t[k] + _ns(dt)
        # inflections: bottom -> climb, top -> a new yo (unless it is surfacing)
        bottom = ~st.climb[k] & (st.z[k] >= s["max_depth_m"][k])
        top = st.climb[k] & ~st.surfacing[k] & (st.z[k] <= CLIMB_TO_M)
        for sel, climb in ((k[bottom], True), (k[top], False)):
            st.climb[sel] = climb
            st.infl[sel] = s["inflection_s"][sel]
        if top.any():
            _new_yo(st, k[top], rng, hp)
        # surfacing: the goal reached or passed by the dead reckoning, or the timer
        r = np.hypot(goal_x[k] - st.dx[k], goal_y[k] - st.dy[k])
        arrive = ~st.surfacing[k] & ((r <= s["arrival_radius_m"][k]) | ((r > st.r_prev[k]) & (st.r_prev[k] < PASS_RANGE_M)))
        timer = ~st.surfacing[k] & ~arrive & (st.t_uw[k] >= s["max_dive_s"][k])
        st.r_prev[k] = r
        go_up = k[arrive | timer]
        st.hit[k[arrive]] = True
        turn = go_up[~st.climb[go_up]]
        st.infl[turn] = s["inflection_s"][turn]
        st.climb[go_up] = True
        st.surfacing[go_up] = True
        back = k[st.surfacing[k] & (st.z[k] <= 0.0)]
        st.z[back] = 0.0
        st.done[back] = True
    return (*geo.offset(lat0, lon0, tx, ty), t)


def _constant_current_of(act, runs, vx, vy, fx, fy, l_true, t_dive, truth: OceanReader, max_depth_m):
    """The constant current each glider of ``act`` aims with: the current in force
    (persistence, anything else), the forecast (fx, fy) (tidal, fleet) or the truth's mean over
    0..max_depth at the true dive position and time (oracle)."""
    cx, cy = np.array(vx, float), np.array(vy, float)
    fc = np.array([runs[j].aim in ("tidal", "fleet") for j in act], bool)
    cx[fc], cy[fc] = fx[fc], fy[fc]
    orc = np.array([runs[j].aim == "oracle" for j in act])
    if orc.any():
        z = np.linspace(0.0, 1.0, 7)[None, :] * max_depth_m[orc][:, None]
        smp = truth.sample(t_dive[orc][:, None], l_true[0][orc][:, None], l_true[1][orc][:, None], z)
        cx[orc], cy[orc] = smp.u_east_mps.mean(axis=1), smp.v_north_mps.mean(axis=1)
    return cx, cy


def _forecasts(act, runs, current, rows, history, model, max_depth_m):
    """Per glider of ``act`` the forecast of its tidal / fleet / hybrid method (NaN otherwise,
    and where it has none yet) from the segments its method's fleet has flown so far."""
    aims = np.array([runs[j].aim for j in act], object)
    fx, fy = np.full(act.size, np.nan), np.full(act.size, np.nan)
    if not np.isin(aims, FORECAST_AIMS).any():
        return fx, fy
    seg = segments(known_rows(runs, rows + [current], history))
    key = pd.MultiIndex.from_frame(seg[["aim_method", "mission", "segment_id"]])
    for aim in sorted(set(aims) & set(FORECAST_AIMS)):
        sel = np.flatnonzero(aims == aim)
        at = key.get_indexer(pd.MultiIndex.from_arrays([aims[sel], [runs[j].mission_id for j in act[sel]],
                                                        np.full(sel.size, current["surfacing_id"][0])]))
        pool = seg[seg["aim_method"] == aim]
        fx[sel], fy[sel] = forecast_currents(aim, pool, seg.iloc[at].reset_index(drop=True), model, max_depth_m[sel])
    return fx, fy


def fly_slocum(runs, truth: OceanReader, model: OceanReader, seed: int, model_error_mps: float,
               history: pd.DataFrame | None = None, stream: tuple[int, ...] = ()):
    """Fly ``runs`` with the truth glider; rows as :func:`pipeline.sim.glider.fly_missions`.
    ``history``: TRUTH rows flown before (earlier waves of :func:`pipeline.sim.forecast.fly_in_waves`)
    that the forecasts may use; ``stream``: extra integers of the random stream's key."""
    from pipeline.sim.glider import _col, _drift, _ms, _table  # the shared surface helpers

    n = len(runs)
    keys = ("speed_mps", "pitch_deg", "max_depth_m", "gps_acquire_s", "surface_time_s", "gps_noise_m",
            "dr_noise_scale", "max_dive_s", "pitch_sd_deg", "aoa_sd_deg", "heading_noise_deg", "depth_noise_m",
            "inflection_s", "arrival_radius_m", "compass_bias_sd_deg", "compass_deviation_deg", "pump_cc",
            "steer_rms_deg", "steer_tau_s")
    s = {key: _col(runs, key).astype(float) for key in keys}
    hp_pump = float(np.median(s["pump_cc"])) * 1e-6
    if not np.allclose(s["pump_cc"], hp_pump * 1e6):
        raise ConfigError("simulator: gliders flown together must share pump_cc")
    hp = hydro.HydroParams(pump_m3=hp_pump)
    dt = float(min(r.settings.time_step_s for r in runs))
    rng = np.random.default_rng([seed, 0x51, n, *stream])
    coef = compass(seed, np.array([r.glider_index for r in runs]), s["compass_bias_sd_deg"] * s["dr_noise_scale"],
                   s["compass_deviation_deg"] * s["dr_noise_scale"])
    names = [r.mission_id for r in runs]
    n_surf = np.array([r.spec.n_segments + 1 for r in runs])
    wpts = [np.array(r.spec.waypoints_deg) for r in runs]
    wpts = [np.stack([quantize_deg(w[:, 0], WAYPOINT_DECIMALS), quantize_deg(w[:, 1], WAYPOINT_DECIMALS)], 1) for w in wpts]
    ocean_aim = np.array([r.aim in ("ocean", "hybrid") for r in runs])
    corr_setting = np.array([r.settings.current_correction for r in runs])

    t_arr = np.array([r.spec.start_utc for r in runs], dtype="datetime64[ns]")
    t_dive_prev = t_arr.copy()
    p_lat = np.array([r.spec.start_lat_deg for r in runs])
    p_lon = np.array([r.spec.start_lon_deg for r in runs])
    dr_lat, dr_lon = np.full(n, np.nan), np.full(n, np.nan)        # firmware DR on arrival
    drw_lat, drw_lon = np.full(n, np.nan), np.full(n, np.nan)      # water-only DR on arrival
    t_uw = np.full(n, np.nan)
    avg_speed = s["speed_mps"].copy()
    prev_w = np.full((n, 2), np.nan)
    prev_len = np.full(n, np.nan)
    wpt_index = np.zeros(n, dtype=int)
    timed_out = np.zeros(n, dtype=bool)
    rows = []
    for i in range(int(n_surf.max())):
        act = np.nonzero(n_surf > i)[0]
        m = act.size
        z_gps = rng.standard_normal((m, 4))
        t_l = _ms(t_arr[act] + _ns(s["gps_acquire_s"][act]))
        f_true = _drift(p_lat[act], p_lon[act], t_arr[act], s["gps_acquire_s"][act], truth)
        l_lat, l_lon = gps_fix(*f_true, z_gps[:, 0], z_gps[:, 1], s["gps_noise_m"][act])
        post_s = np.minimum(POSTFIX_S, s["surface_time_s"][act])
        p_true = _drift(*f_true, t_l, post_s, truth)
        t_p = t_l + _ns(post_s)
        pf_lat, pf_lon = gps_fix(*p_true, z_gps[:, 2], z_gps[:, 3], s["gps_noise_m"][act])
        if i == 0:
            v23x = v23y = vx = vy = np.zeros(m)
        else:
            de, dn = geo.enu(drw_lat[act], drw_lon[act], l_lat, l_lon)
            v23x, v23y = de / t_uw[act], dn / t_uw[act]
            de, dn = geo.enu(drw_lat[act], drw_lon[act], pf_lat, pf_lon)
            since = (t_p - t_dive_prev[act]) / np.timedelta64(1, "s")
            vx, vy = de / since, dn / since
        t_dive0 = _ms(t_l + _ns(s["surface_time_s"][act]))
        l_true = _drift(*p_true, t_p, s["surface_time_s"][act] - post_s, truth)
        w = np.stack([wpts[k][wpt_index[k] % len(wpts[k])] for k in act])
        corr = corr_setting[act]
        u_avg = avg_speed[act]
        ag_lat, ag_lon = aim_glider(l_lat, l_lon, w[:, 0], w[:, 1], vx, vy, speed_mps=u_avg, form="firmware",
                                    correction=corr)
        current = dict(run=act, surfacing_id=np.full(m, i), fix_time_utc=t_l, fix_lat_deg=l_lat, fix_lon_deg=l_lon,
                       wpt_lat_deg=w[:, 0], wpt_lon_deg=w[:, 1], avg_speed_mps=u_avg,
                       first_fix_water_vx_mps=v23x, first_fix_water_vy_mps=v23y)
        fx, fy = _forecasts(act, runs, current, rows, history, model, s["max_depth_m"][act])
        ao_lat, ao_lon = np.full(m, np.nan), np.full(m, np.nan)
        oc = ocean_aim[act]
        if oc.any():
            k = act[oc]
            # hybrid: the model plus the bias (none yet: the model alone, as the replay)
            res = solve_aim(l_lat[oc], l_lon[oc], w[oc, 0], w[oc, 1], t_l[oc], model, speed_mps=u_avg[oc],
                            pitch_deg=s["pitch_deg"][k], max_depth_m=s["max_depth_m"][k], time_step_s=dt,
                            tolerance_m=ReplayParams().tolerance_m, max_flights=ReplayParams().max_iterations,
                            max_dive_s=float(s["max_dive_s"][k].max()), bias_east_mps=np.nan_to_num(fx[oc]),
                            bias_north_mps=np.nan_to_num(fy[oc]))
            ao_lat[oc], ao_lon[oc] = res.lat_deg, res.lon_deg
        # persistence / tidal / fleet / oracle: the exact constant-current aim with the current in
        # force / the forecast / the true depth-mean current at the dive position and time
        cx, cy = _constant_current_of(act, runs, vx, vy, fx, fy, l_true, t_dive0, truth, s["max_depth_m"][act])
        we, wn = geo.enu(l_lat, l_lon, w[:, 0], w[:, 1])
        _, t_c, ok_c = constant_current_aim(we, wn, cx, cy, u_avg)
        const = np.array([runs[j].aim in ("persistence", "tidal", "fleet", "oracle") for j in act]) & ok_c
        ac_lat, ac_lon = geo.offset(l_lat, l_lon, we - cx * np.nan_to_num(t_c), wn - cy * np.nan_to_num(t_c))
        ao_lat, ao_lon = np.where(const, ac_lat, ao_lat), np.where(const, ac_lon, ao_lon)
        use_ocean = (oc | const) & np.isfinite(ao_lat)
        goal_lat, goal_lon = np.where(use_ocean, ao_lat, w[:, 0]), np.where(use_ocean, ao_lon, w[:, 1])
        steer_corr = corr & ~use_ocean
        a_lat, a_lon = np.where(use_ocean, ao_lat, ag_lat), np.where(use_ocean, ao_lon, ag_lon)
        gx, gy = geo.enu(l_lat, l_lon, goal_lat, goal_lon)
        heading = commanded_heading_deg(0.0, 0.0, gx, gy, vx, vy, u_avg, steer_corr)
        err_true = geo.inverse(p_lat[act], p_lon[act], prev_w[act, 0], prev_w[act, 1])[0]
        row = dict(
            run=act, surfacing_id=np.full(m, i), arrive_time_utc=t_arr[act],
            because=np.where(i == 0, "start", np.where(timed_out[act], "max_dive_time", "waypoint")),
            true_lat_deg=p_lat[act], true_lon_deg=p_lon[act], dr_lat_deg=dr_lat[act], dr_lon_deg=dr_lon[act],
            fix_time_utc=t_l, fix_lat_deg=l_lat, fix_lon_deg=l_lon, true_fix_lat_deg=f_true[0],
            true_fix_lon_deg=f_true[1], dive_time_utc=t_dive0, true_dive_lat_deg=l_true[0], true_dive_lon_deg=l_true[1],
            water_vx_mps=vx, water_vy_mps=vy, first_fix_water_vx_mps=v23x, first_fix_water_vy_mps=v23y,
            avg_speed_mps=u_avg, prev_wpt_lat_deg=prev_w[act, 0], prev_wpt_lon_deg=prev_w[act, 1],
            segment_length_m=prev_len[act], surfacing_error_m=err_true,
            wpt_lat_deg=w[:, 0], wpt_lon_deg=w[:, 1], aim_glider_lat_deg=ag_lat, aim_glider_lon_deg=ag_lon,
            aim_ocean_lat_deg=ao_lat, aim_ocean_lon_deg=ao_lon, aim_lat_deg=a_lat, aim_lon_deg=a_lon,
            heading_deg=heading, dive_duration_s=np.full(m, np.nan), true_speed_mps=np.full(m, np.nan),
            heading_residual_rms_deg=np.full(m, np.nan),
            dr_error_east_m=np.full(m, np.nan), dr_error_north_m=np.full(m, np.nan))
        rows.append(row)
        go = n_surf[act] > i + 1
        if not go.any():
            continue
        k = act[go]
        st = _Dive({key: v[k] for key, v in s.items()}, k.size)
        end_lat, end_lon, end_t = fly_dives(st, t_dive0[go], l_true[0][go], l_true[1][go], gx[go], gy[go], vx[go],
                                            vy[go], u_avg[go], steer_corr[go], coef[k], truth, rng, dt, hp,
                                            [names[j] for j in k])
        p_lat[k], p_lon[k], t_arr[k] = end_lat, end_lon, end_t
        t_dive_prev[k] = t_dive0[go]
        dr_lat[k], dr_lon[k] = geo.offset(l_lat[go], l_lon[go], st.dx, st.dy)
        drw_lat[k], drw_lon[k] = geo.offset(l_lat[go], l_lon[go], st.wx, st.wy)
        t_uw[k] = st.t_uw
        avg_speed[k] = np.where(st.glide_s > 0, st.udr_sum / np.maximum(st.glide_s, 1e-9), avg_speed[k])
        timed_out[k] = ~st.hit
        wpt_index[k] += st.hit
        prev_w[k] = w[go]
        prev_len[k] = geo.inverse(l_lat[go], l_lon[go], w[go, 0], w[go, 1])[0]
        ee, en = geo.enu(dr_lat[k], dr_lon[k], end_lat, end_lon)
        row["dive_duration_s"][go], row["true_speed_mps"][go] = st.t_uw, st.u_sum / np.maximum(st.t_uw, 1e-9)
        row["dr_error_east_m"][go], row["dr_error_north_m"][go] = ee, en
        row["heading_residual_rms_deg"][go] = np.sqrt(st.res2_sum / np.maximum(st.t_uw, 1e-9))
    return _table(runs, rows, model_error_mps, seed)
