"""The truth glider (pipeline.sim.hydro + pipeline.sim.slocum): hydrodynamics cross-checked with
the gliderflight package (Merckelbach's own implementation), navigation against geometry, and
the truth shown to differ from the replay's kinematic model (a test that fails when the
simulator is switched back to it)."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.sim import fields, hydro
from pipeline.sim.glider import fly_missions, runs_of


def _fly(sc, aim=None, seed=0):
    model = fields.model_field(sc)
    return fly_missions(runs_of(sc, aim), fields.truth_field(sc, model), model, seed)


@pytest.mark.parametrize("pitch_deg", [15.0, 20.0, 26.0, 35.0])
@pytest.mark.parametrize("depth_m,climbing", [(5.0, False), (55.0, False), (5.0, True), (55.0, True)])
def test_steady_flight_matches_gliderflight(pitch_deg, depth_m, climbing):
    gf = pytest.importorskip("gliderflight")
    p = hydro.HydroParams()
    gm = gf.SteadyStateGliderModel(rho0=p.rho_surface_kgpm3)
    # the same glider: gliderflight's total lift slope is aw + ah
    gm.define(Cd0=p.cd0, Cd1=p.cd1_per_rad2, ah=p.ah_per_rad - 1e-9, aw=1e-9, S=p.area_m2, Vg=p.volume_m3,
              mg=p.rho_surface_kgpm3 * p.volume_m3, epsilon=p.compressibility_per_pa)
    rho = float(hydro.density_kgpm3(depth_m, p))
    vbp = p.pump_m3 if climbing else -p.pump_m3
    fb, fg = gm.compute_FB_and_Fg(depth_m * hydro.PA_PER_M, rho, vbp)
    pitch = np.deg2rad(pitch_deg) * (1 if climbing else -1)
    alpha_gf, u_gf = gm.solve_model(rho, np.array([fb]), np.array([pitch]), fg)
    alpha = hydro.angle_of_attack_rad(np.deg2rad(pitch_deg), p)
    u, w = hydro.steady_velocity_mps(np.deg2rad(pitch_deg), alpha, depth_m, climbing, p)
    assert abs(alpha - abs(alpha_gf[0])) < 2e-3 * abs(alpha_gf[0])   # gliderflight interpolates a table
    gamma = abs(pitch + alpha_gf[0])
    np.testing.assert_allclose([u, w], [u_gf[0] * np.cos(gamma), u_gf[0] * np.sin(gamma)], rtol=3e-3)


def test_speed_at_the_demo_pitch():
    p = hydro.HydroParams()
    alpha = hydro.angle_of_attack_rad(np.deg2rad(26.0), p)
    u, w = hydro.steady_velocity_mps(np.deg2rad(26.0), alpha, 30.0, False, p)
    assert 3.5 < np.rad2deg(alpha) < 4.5
    assert 0.21 < u < 0.25 and 0.12 < w < 0.15


def test_perfect_sensors_in_still_water_arrive_within_the_radius(make_scenario):
    # no current, no sensor error, no yo-to-yo variation: the DR is the truth, so the firmware
    # surfaces within its arrival radius (+ one step) of every waypoint it hits
    sc = make_scenario(ocean={"field": "uniform", "options": {}},
                       glider={"flight_model": "slocum", "pitch_sd_deg": 0.0, "aoa_sd_deg": 0.0})
    df = _fly(sc, "glider")
    seg = df[df.surfacing_id > 0]
    assert (seg.because == "waypoint").all()
    assert seg.surfacing_error_m.max() < 10.0 + 0.25 * 20.0 + 1.0
    # the DR starts from the fix L as printed (DDMM.MMM: up to 1.2 m from the truth) and adds the
    # "current" that this rounding made of the previous dive (up to 1.2 m + 1.2 m again)
    np.testing.assert_allclose(np.hypot(seg.dr_error_east_m.dropna(), seg.dr_error_north_m.dropna()), 0.0, atol=3.7)


def test_current_update_is_the_true_current_with_perfect_sensors(make_scenario):
    sc = make_scenario(ocean={"field": "uniform", "options": {"u_east_mps": 0.1, "v_north_mps": -0.05}},
                       glider={"flight_model": "slocum", "pitch_sd_deg": 0.0, "aoa_sd_deg": 0.0})
    df = _fly(sc, "glider")
    later = df[df.surfacing_id > 0]
    # 2 -> 3: (first fix - water-only DR) / time under water; the 3 -> 4 counts the whole time
    # since the dive (surface drift included), so it is the true current too in a uniform field
    # (the fixes are DDMM.MMM: up to 2.7 m of the displacement over the time under water)
    t_uw = df.dive_duration_s.to_numpy()[:-1]
    for col, v in (("first_fix_water_vx_mps", 0.1), ("first_fix_water_vy_mps", -0.05), ("water_vx_mps", 0.1),
                   ("water_vy_mps", -0.05)):
        assert (np.abs(later[col].to_numpy() - v) * t_uw).max() < 2.7, col
    # m_avg_speed is updated from the dive before: the hydrodynamic speed, not the setting
    assert (np.abs(later.avg_speed_mps - 0.75 / 3.6) > 0.01).all()


def test_compass_error_shows_as_a_lateral_dr_error(make_scenario):
    sc = make_scenario(ocean={"field": "uniform", "options": {}},
                       glider={"flight_model": "slocum", "pitch_sd_deg": 0.0, "aoa_sd_deg": 0.0, "dr_noise_scale": 1.0,
                               "compass_bias_sd_deg": 3.0, "compass_deviation_deg": 0.0, "heading_noise_deg": 0.0,
                               "depth_noise_m": 0.0})
    df = _fly(sc, "glider", seed=4)
    seg = df[(df.surfacing_id > 0) & df.dr_error_east_m.notna()]
    # a constant bias b rotates the true track by b: |DR error| = 2 sin(b/2) x distance flown
    err = np.hypot(seg.dr_error_east_m, seg.dr_error_north_m)
    ratio = err / (seg.true_speed_mps * seg.dive_duration_s)
    assert ratio.std() < 0.05 * ratio.mean()          # one bias, every heading
    assert 0.001 < ratio.mean() < 0.2


def test_truth_is_not_the_replays_flight_model(make_scenario):
    """Zero model error, perfect sensors, a sheared current: the model-aiming glider aims with the
    replay's kinematic flight. When the truth is that flight it hits every waypoint to a few
    metres (a tautology); the hydrodynamic, firmware-steered truth misses by a measured amount.
    This fails when the simulator flies the replay's model again."""
    kin = _fly(make_scenario(glider={"flight_model": "kinematic"}), "ocean")
    slo = _fly(make_scenario(glider={"flight_model": "slocum", "dr_noise_scale": 0.0}), "ocean")
    e_kin = kin[kin.surfacing_id > 0].surfacing_error_m
    e_slo = slo[slo.surfacing_id > 0].surfacing_error_m
    assert e_kin.max() < 3.0
    assert e_slo.median() > 30.0, e_slo.describe()
    # the flight itself: the kinematic truth flies the replay's U; the hydrodynamic one does not
    assert np.allclose(kin[kin.surfacing_id < kin.surfacing_id.max()].true_speed_mps, 0.75 / 3.6, rtol=1e-6)
    sp = slo[slo.surfacing_id < slo.surfacing_id.max()].true_speed_mps
    assert sp.std() > 0.002, sp   # yos, inflections and the buoyancy at depth: it varies dive to dive
    print(f"ocean aiming, zero model error: kinematic truth max {e_kin.max():.1f} m; hydrodynamic truth median "
          f"{e_slo.median():.0f} m, max {e_slo.max():.0f} m; true speed {sp.min():.4f}-{sp.max():.4f} m/s")
