"""Simulator scenarios: data files ``pipeline/sim/scenarios/<name>.toml`` (built in, shipped with
the package) or any TOML path, loaded and validated.

A scenario says where and when virtual gliders fly (region, missions with start, waypoint list
and number of segments), how they fly (speed, pitch, yo depth, aiming), how noisy their fixes and
dead reckoning are, which ocean model the archive ships (an analytic field of
:mod:`pipeline.ocean.zoo` written as native ROMS files) and how wrong that model is (the
model-error field the truth adds to it). Nothing in it is code: ``docs/simulator.md`` lists the
keys.
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any, get_args

import numpy as np

from pipeline.config import PAPER_MAX_DEPTH_M, PAPER_PITCH_DEG, PAPER_SPEED_MPS
from pipeline.config_reader import no_extra, read_toml, take
from pipeline.errors import ConfigError
from pipeline.types import AimMethod, ModelErrorKind, OnboardForm, SimFlightModel

#: the built-in scenarios (package data, so an installed wheel has the demo): a bare name resolves here
SCENARIOS_DIR = Path(__file__).resolve().parent / "scenarios"
_NAME = re.compile(r"^[a-z][a-z0-9_]*$")


@dataclass(frozen=True)
class GliderSettings:
    """How a virtual glider flies and navigates (``[glider]`` defaults, per-glider overrides)."""

    speed_mps: float = PAPER_SPEED_MPS
    pitch_deg: float = PAPER_PITCH_DEG
    max_depth_m: float = PAPER_MAX_DEPTH_M
    #: u_use_current_correction of the .mi file
    current_correction: bool = True
    #: the aiming method it flies (pipeline.types.AimMethod): "glider" (on-board, the firmware's
    #: steering), "ocean" (the model's aim point), or any other method of the registry (truth glider)
    aim: AimMethod = "glider"
    onboard_form: OnboardForm = "firmware"
    #: GPS fix error, 1-sigma per horizontal axis (m)
    gps_noise_m: float = 5.0
    #: scale of the dead-reckoning error drawn from pipeline.config.UkfNoise (0: perfect DR)
    dr_noise_scale: float = 1.0
    #: whether the glider's depth sensor observes its forward speed (then only the lateral body
    #: velocity random walk and heading noise make the dead-reckoning error)
    dr_pressure: bool = True
    #: arrival at the surface -> first good GPS fix (s)
    gps_acquire_s: float = 60.0
    #: first fix -> dive (s); the glider drifts with the surface current meanwhile
    surface_time_s: float = 600.0
    #: the glider surfaces after this long underwater even short of its aim point (the .mi's
    #: no-comms surfacing, when_secs); it keeps the waypoint
    max_dive_s: float = 21600.0
    #: flight-model integration step (s)
    time_step_s: float = 20.0
    #: the truth: "slocum" (hydrodynamic flight + firmware navigation, pipeline.sim.slocum) or
    #: "kinematic" (the replay's sawtooth, one aim per dive, DR error drawn from UkfNoise)
    flight_model: SimFlightModel = "slocum"
    #: buoyancy pump displacement either side of neutral (cc); sets the hydrodynamic speed
    pump_cc: float = 110.0
    #: yo-to-yo standard deviation of the pitch (deg) and of the angle of attack (deg)
    pitch_sd_deg: float = 3.0
    aoa_sd_deg: float = 0.6
    #: compass: constant bias (1-sigma across gliders), heading-dependent deviation (RMS over
    #: headings) and white heading noise per sample (the paper's 1 deg RMS), deg
    compass_bias_sd_deg: float = 2.0
    compass_deviation_deg: float = 1.5
    heading_noise_deg: float = 1.0
    #: autopilot heading-control error m_heading - c_heading: AR(1), RMS (deg) and time constant (s)
    steer_rms_deg: float = 10.0
    steer_tau_s: float = 60.0
    #: depth sensor noise per sample (m)
    depth_noise_m: float = 0.05
    #: time of a yo inflection, pumping without gliding (s)
    inflection_s: float = 30.0
    #: the .mi's when_wpt_dist: the waypoint is hit when the DR position comes this close (m)
    arrival_radius_m: float = 10.0

    def validate(self, where: str) -> None:
        for k in ("speed_mps", "max_depth_m", "time_step_s", "max_dive_s"):
            if not getattr(self, k) > 0:
                raise ConfigError(f"{where}: {k} must be > 0, got {getattr(self, k)!r}")
        if self.flight_model not in get_args(SimFlightModel):
            raise ConfigError(f"{where}: flight_model must be one of {get_args(SimFlightModel)}, got {self.flight_model!r}")
        for k in ("pump_cc", "arrival_radius_m", "steer_tau_s"):
            if not getattr(self, k) > 0:
                raise ConfigError(f"{where}: {k} must be > 0, got {getattr(self, k)!r}")
        for k in ("gps_noise_m", "dr_noise_scale", "gps_acquire_s", "surface_time_s", "pitch_sd_deg", "aoa_sd_deg",
                  "compass_bias_sd_deg", "compass_deviation_deg", "heading_noise_deg", "depth_noise_m", "inflection_s", "steer_rms_deg"):
            if not getattr(self, k) >= 0:
                raise ConfigError(f"{where}: {k} must be >= 0, got {getattr(self, k)!r}")
        if not 0 < self.pitch_deg < 90:
            raise ConfigError(f"{where}: pitch_deg must be in (0, 90), got {self.pitch_deg!r}")
        if self.aim not in get_args(AimMethod):
            raise ConfigError(f"{where}: aim must be one of {get_args(AimMethod)}, got {self.aim!r}")
        if self.flight_model == "kinematic" and self.aim not in ("glider", "ocean"):
            raise ConfigError(f"{where}: aim {self.aim!r} needs flight_model = 'slocum'")
        if self.onboard_form not in get_args(OnboardForm):
            raise ConfigError(f"{where}: onboard_form must be one of {get_args(OnboardForm)}, got {self.onboard_form!r}")


@dataclass(frozen=True)
class MissionSpec:
    """One goto_list mission: start, waypoint list (looped, as ``num_legs_to_run = -1``) and the
    number of segments flown before the glider is recovered."""

    start_utc: np.datetime64
    start_lat_deg: float
    start_lon_deg: float
    waypoints_deg: tuple[tuple[float, float], ...]  # (lat, lon)
    n_segments: int


@dataclass(frozen=True)
class GliderSpec:
    name: str
    settings: GliderSettings
    missions: tuple[MissionSpec, ...]


@dataclass(frozen=True)
class OceanSpec:
    """The model hindcast the archive ships: a :mod:`pipeline.ocean.zoo` field written as ROMS."""

    field: str = "coastal"
    #: keyword arguments of the field class
    options: tuple[tuple[str, Any], ...] = ()
    grid_step_km: float = 2.0
    n_levels: int = 10
    time_step_h: float = 1.0
    #: one NetCDF file per this many hours
    file_hours: int = 24
    angle_deg: float = 0.0


@dataclass(frozen=True)
class ModelErrorSpec:
    """Truth = model + a correlated random current (``pipeline.ocean.zoo.CorrelatedError``)."""

    rms_mps: float = 0.05
    length_scale_km: float = 20.0
    time_scale_h: float = 24.0
    #: random Fourier modes of the field (more: closer to Gaussian, slower)
    n_modes: int = 64
    #: "added": truth = model + the correlated random current above; "lagged": truth = the model's
    #: own circulation ``lag`` later (eddies drifted on, tide in another phase), the lag chosen as
    #: the shortest whose measured RMS of truth - model reaches rms_mps (pipeline.sim.fields);
    #: "smoothed": truth = the real ROMS file of [ocean] field "roms", model = its low-pass over
    #: length_scale_km plus the constant bias whose measured error reaches rms_mps
    #: (pipeline.sim.realfield)
    kind: ModelErrorKind = "added"


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    seed: int
    lat_range_deg: tuple[float, float]
    lon_range_deg: tuple[float, float]
    ocean: OceanSpec
    model_error: ModelErrorSpec
    gliders: tuple[GliderSpec, ...]
    source: str = ""

    def with_model_error(self, rms_mps: float) -> Scenario:
        """The same scenario with the model-error RMS set to ``rms_mps`` (m/s per component)."""
        if rms_mps < 0:
            raise ConfigError(f"scenario {self.name}: model error must be >= 0 m/s, got {rms_mps!r}")
        return replace(self, model_error=replace(self.model_error, rms_mps=float(rms_mps)))


#: where a scenario's keys are listed (said by the unknown-key errors)
_no_extra = functools.partial(no_extra, see="docs/simulator.md")


def _utc(text: str, where: str) -> np.datetime64:
    t = text.strip()
    if t.endswith("Z"):
        t = t[:-1]
    elif re.search(r"[+-]\d\d:?\d\d$", t[10:]):
        raise ConfigError(f"{where}: give times in UTC ('...Z'), got {text!r}")
    try:
        return np.datetime64(t, "ns")
    except ValueError:
        raise ConfigError(f"{where}: not an ISO UTC time: {text!r} (e.g. '2009-04-22T15:00:00Z')") from None


def _settings(table: dict, base: GliderSettings, where: str) -> GliderSettings:
    changes = {}
    for f in fields(GliderSettings):
        if f.name in table:
            kind = {bool: bool, float: float, str: str}.get(type(getattr(base, f.name)), str)
            changes[f.name] = take(table, f.name, kind, where)
    out = replace(base, **changes)
    out.validate(where)
    return out


def _in_box(lat: float, lon: float, sc_lat, sc_lon, where: str) -> None:
    if not (sc_lat[0] <= lat <= sc_lat[1] and sc_lon[0] <= lon <= sc_lon[1]):
        raise ConfigError(f"{where}: position ({lat}, {lon}) lies outside the scenario region "
                          f"lat {sc_lat}, lon {sc_lon}; move it or widen [region]")


def _mission(t: dict, lat_r, lon_r, where: str) -> MissionSpec:
    start = _utc(take(t, "start_utc", str, where), where)
    lat0 = take(t, "start_lat_deg", float, where)
    lon0 = take(t, "start_lon_deg", float, where)
    _in_box(lat0, lon0, lat_r, lon_r, f"{where} start")
    raw = take(t, "waypoints", list, where)
    if not raw:
        raise ConfigError(f"{where}: 'waypoints' is empty; give [[lat, lon], ...] in decimal degrees")
    wpts = []
    for i, p in enumerate(raw):
        if not (isinstance(p, list) and len(p) == 2 and all(isinstance(x, (int, float)) for x in p)):
            raise ConfigError(f"{where}: waypoints[{i}] must be [lat, lon] (decimal degrees), got {p!r}")
        _in_box(float(p[0]), float(p[1]), lat_r, lon_r, f"{where} waypoints[{i}]")
        wpts.append((float(p[0]), float(p[1])))
    n = take(t, "segments", int, where)
    if n < 1:
        raise ConfigError(f"{where}: 'segments' must be >= 1, got {n}")
    _no_extra(t, where)
    return MissionSpec(start, lat0, lon0, tuple(wpts), n)


def _range(t: dict, key: str, where: str) -> tuple[float, float]:
    v = take(t, key, list, where)
    if len(v) != 2 or not all(isinstance(x, (int, float)) for x in v) or not v[0] < v[1]:
        raise ConfigError(f"{where}: '{key}' must be [min, max] with min < max, got {v!r}")
    return float(v[0]), float(v[1])


def parse_scenario(data: dict, source: str = "<dict>") -> Scenario:
    """Validate a scenario's TOML content (as parsed by :func:`pipeline.config_reader.read_toml`)
    into a :class:`Scenario`."""
    d = {k: (dict(v) if isinstance(v, dict) else v) for k, v in data.items()}
    name = take(d, "name", str, source)
    if not _NAME.match(name):
        raise ConfigError(f"{source}: name must match {_NAME.pattern} (it names files and missions), got {name!r}")
    where = f"{source} [scenario {name}]"
    description = take(d, "description", str, where, "")
    seed = take(d, "seed", int, where, 0)
    region = take(d, "region", dict, where)
    lat_r = _range(region, "lat_deg", f"{where} [region]")
    lon_r = _range(region, "lon_deg", f"{where} [region]")
    _no_extra(region, f"{where} [region]")
    o = take(d, "ocean", dict, where, {})
    ocean = OceanSpec(
        field=take(o, "field", str, f"{where} [ocean]", "coastal"),
        options=tuple(sorted(take(o, "options", dict, f"{where} [ocean]", {}).items())),
        grid_step_km=take(o, "grid_step_km", float, f"{where} [ocean]", 2.0),
        n_levels=take(o, "n_levels", int, f"{where} [ocean]", 10),
        time_step_h=take(o, "time_step_h", float, f"{where} [ocean]", 1.0),
        file_hours=take(o, "file_hours", int, f"{where} [ocean]", 24),
        angle_deg=take(o, "angle_deg", float, f"{where} [ocean]", 0.0),
    )
    _no_extra(o, f"{where} [ocean]")
    if ocean.grid_step_km <= 0 or ocean.n_levels < 2 or ocean.time_step_h <= 0 or ocean.file_hours < 1:
        raise ConfigError(f"{where} [ocean]: grid_step_km > 0, n_levels >= 2, time_step_h > 0 and file_hours >= 1 needed")
    e = take(d, "model_error", dict, where, {})
    err = ModelErrorSpec(
        rms_mps=take(e, "rms_mps", float, f"{where} [model_error]", 0.05),
        length_scale_km=take(e, "length_scale_km", float, f"{where} [model_error]", 20.0),
        time_scale_h=take(e, "time_scale_h", float, f"{where} [model_error]", 24.0),
        n_modes=take(e, "n_modes", int, f"{where} [model_error]", 64),
        kind=take(e, "kind", str, f"{where} [model_error]", "added"),
    )
    _no_extra(e, f"{where} [model_error]")
    if err.rms_mps < 0 or err.length_scale_km <= 0 or err.time_scale_h <= 0 or err.n_modes < 1:
        raise ConfigError(f"{where} [model_error]: rms_mps >= 0, positive scales and n_modes >= 1 needed, got {err!r}")
    if err.kind not in get_args(ModelErrorKind):
        raise ConfigError(f"{where} [model_error]: kind must be one of {get_args(ModelErrorKind)}, got {err.kind!r}")
    if err.kind == "smoothed" and ocean.field != "roms":
        raise ConfigError(f"{where} [model_error]: kind 'smoothed' low-passes a real ROMS truth; set [ocean] field = "
                          f"'roms' (and options.path), not {ocean.field!r}")
    defaults = _settings(take(d, "glider", dict, where, {}), GliderSettings(), f"{where} [glider]")
    gliders = []
    for gi, g in enumerate(take(d, "gliders", list, where)):
        gw = f"{where} gliders[{gi}]"
        g = dict(g)
        gname = take(g, "name", str, gw)
        if not _NAME.match(gname):
            raise ConfigError(f"{gw}: glider name must match {_NAME.pattern} (no '-': mission ids are "
                              f"<glider>-<year>-<yday>-<n>), got {gname!r}")
        missions = tuple(_mission(dict(m), lat_r, lon_r, f"{gw} missions[{mi}]")
                         for mi, m in enumerate(take(g, "missions", list, gw)))
        if not missions:
            raise ConfigError(f"{gw}: no missions")
        settings = _settings(g, defaults, gw)
        _no_extra(g, gw)
        gliders.append(GliderSpec(gname, settings, missions))
    _no_extra(d, where)
    if not gliders:
        raise ConfigError(f"{where}: 'gliders' is empty")
    if len({g.name for g in gliders}) != len(gliders):
        raise ConfigError(f"{where}: glider names must be unique")
    return Scenario(name, description, seed, lat_r, lon_r, ocean, err, tuple(gliders), source)


def load_scenario(path_or_name: str | Path) -> Scenario:
    """Load a built-in scenario ``pipeline/sim/scenarios/<name>.toml`` (a bare name) or a TOML file path.

    Raises
    ------
    ConfigError
        The file is missing, is not TOML, or a key is missing, unknown or out of range.
    """
    p = Path(path_or_name)
    if p.suffix != ".toml" and not p.exists():
        p = SCENARIOS_DIR / f"{path_or_name}.toml"
    if not p.is_file():
        known = sorted(x.stem for x in SCENARIOS_DIR.glob("*.toml"))
        raise ConfigError(f"scenario {path_or_name!s}: no such file {p}; known scenarios: {', '.join(known) or '(none)'}")
    return parse_scenario(read_toml(p, "scenario"), str(p))
