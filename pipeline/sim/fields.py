"""The simulator's oceans: the model (an analytic field of :mod:`pipeline.ocean.zoo`, shipped as
native ROMS files) and the truth the virtual gliders fly through (model + model-error field, the
model later, or, for ``kind = "smoothed"``, a real ROMS file whose low-pass is the model)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from dataclasses import fields as dc_fields
from pathlib import Path

import numpy as np

from pipeline.errors import ConfigError
from pipeline.ocean import zoo
from pipeline.ocean.base import AnalyticField
from pipeline.ocean.generator import write_roms
from pipeline.sim.realfield import RomsCycle
from pipeline.sim.scenario import Scenario

#: scenario ``[ocean] field`` names -> zoo classes
FIELDS: dict[str, type[AnalyticField]] = {
    "coastal": zoo.CoastalField, "uniform": zoo.UniformCurrent, "sheared": zoo.ShearedCurrent,
    "eddy": zoo.RotatingEddy, "tidal": zoo.TidalEllipse, "roms": RomsCycle,
}
#: field parameters a scenario does not set (the smoothed model's are derived from [model_error])
_NOT_OPTIONS = {"name", "epoch", "synthetic", "attrs", "fields", "smooth_km", "bias_mps", "lat_range_deg",
                "lon_range_deg"}
#: the model-error field differs from the model's own seed by this offset
_ERROR_SEED_OFFSET = 7919


def _epoch(scenario: Scenario) -> np.datetime64:
    first = min(m.start_utc for g in scenario.gliders for m in g.missions)
    return first.astype("datetime64[D]").astype("datetime64[ns]")


def model_field(scenario: Scenario) -> AnalyticField:
    """The scenario's ocean model as an analytic field (``[ocean] field`` + ``options``)."""
    where = f"{scenario.source} [ocean]"
    cls = FIELDS.get(scenario.ocean.field)
    if cls is None:
        raise ConfigError(f"{where}: unknown field {scenario.ocean.field!r}; use one of {sorted(FIELDS)}")
    opts = dict(scenario.ocean.options)
    allowed = {f.name for f in dc_fields(cls)} - _NOT_OPTIONS
    extra = set(opts) - allowed
    if extra:
        raise ConfigError(f"{where}: options {sorted(extra)} are not parameters of {cls.__name__}; "
                          f"allowed: {sorted(allowed)}")
    if "coast" in opts:
        pts = opts["coast"]
        if not (isinstance(pts, list) and len(pts) == 2 and all(isinstance(p, list) and len(p) == 2 for p in pts)):
            raise ConfigError(f"{where}: options.coast must be [[lat1, lon1], [lat2, lon2]] (land to the right "
                              f"looking from point 1 to point 2), got {pts!r}")
        opts["coast"] = zoo.StraightCoast(float(pts[0][0]), float(pts[0][1]), float(pts[1][0]), float(pts[1][1]))
    for key in ("lat_range", "lon_range"):
        if key in opts:
            opts[key] = tuple(float(x) for x in opts[key])
    if "seed" in allowed:
        opts.setdefault("seed", scenario.seed)
    if cls is RomsCycle:  # a real file is cut to the region
        opts.update(lat_range_deg=scenario.lat_range_deg, lon_range_deg=scenario.lon_range_deg)
    try:
        base = cls(name=f"{scenario.name}-model", epoch=_epoch(scenario), **opts)
    except TypeError as exc:
        raise ConfigError(f"{where}: bad options for {cls.__name__}: {exc}") from None
    if scenario.model_error.kind == "smoothed" and scenario.model_error.rms_mps > 0:
        return _smoothed(scenario, base)
    return base


def error_field(scenario: Scenario) -> AnalyticField:
    """The model-error field of ``[model_error]`` (RMS per component, correlation scales)."""
    e = scenario.model_error
    lat0 = 0.5 * sum(scenario.lat_range_deg)
    lon0 = 0.5 * sum(scenario.lon_range_deg)
    return zoo.CorrelatedError(name=f"{scenario.name}-model-error", epoch=_epoch(scenario), rms_mps=e.rms_mps,
                               length_scale_m=e.length_scale_km * 1e3, time_scale_s=e.time_scale_h * 3600.0,
                               seed=scenario.seed + _ERROR_SEED_OFFSET, n_modes=e.n_modes, origin_lat_deg=lat0,
                               origin_lon_deg=lon0)


@dataclass
class LaggedField(AnalyticField):
    """``base`` as it is ``lag_s`` seconds later: the same circulation, eddies drifted on, the
    tide in another phase (a truth the model does not contain as an additive term)."""

    base: AnalyticField | None = None
    lag_s: float = 0.0

    def velocity(self, t_s, lat, lon, depth):
        shift = (self.epoch - self.base.epoch) / np.timedelta64(1, "s")
        return self.base.velocity(np.asarray(t_s, float) + shift + self.lag_s, lat, lon, depth)


#: lags tried for a ``lagged`` truth (s): every 3 h up to 30 days
_LAGS_S = np.arange(0.0, 30 * 86400.0 + 1, 3 * 3600.0)


def _differences(scenario: Scenario, truth: AnalyticField, model: AnalyticField) -> tuple[np.ndarray, np.ndarray]:
    """truth - model (east, north; m/s) on the grid of :func:`measured_error_mps` (NaN: land)."""
    lat = np.linspace(*scenario.lat_range_deg, 12)
    lon = np.linspace(*scenario.lon_range_deg, 12)
    depth = max(m for g in scenario.gliders for m in [g.settings.max_depth_m])
    times = _epoch(scenario) + (np.arange(32) * 6 * 3600 * 10**9).astype("timedelta64[ns]")
    t, la, lo, z = np.meshgrid(times, lat, lon, [0.0, 0.5 * depth, depth], indexing="ij")
    a, b = truth.sample(t, la, lo, z), model.sample(t, la, lo, z)
    return a.u_east_mps - b.u_east_mps, a.v_north_mps - b.v_north_mps


def measured_error_mps(scenario: Scenario, truth: AnalyticField, model: AnalyticField) -> float:
    """RMS per component of truth - model, measured on a 12 x 12 grid of the scenario's region,
    at 0, 1/2 and all of the gliders' dive depth, every 6 h over the first 8 days of its missions
    (water points only)."""
    du, dv = _differences(scenario, truth, model)
    return float(np.sqrt(0.5 * np.nanmean(du**2 + dv**2)))


def _smoothed(scenario: Scenario, truth: RomsCycle) -> RomsCycle:
    """The model of a ``smoothed`` truth: ``truth`` low-passed over ``[model_error]
    length_scale_km`` plus the constant bias b (both components) whose measured error reaches
    ``rms_mps``: with d = truth - low-pass, RMS^2 = s - b m + b^2 (s = RMS^2 of d, m = mean of
    d_east + d_north), the larger root; levels below the smallest reachable RMS are refused."""
    e = scenario.model_error
    smooth = dataclasses.replace(truth, smooth_km=e.length_scale_km)
    du, dv = _differences(scenario, truth, smooth)
    s = 0.5 * np.nanmean(du**2 + dv**2)
    m = np.nanmean(du) + np.nanmean(dv)
    disc = m**2 - 4.0 * (s - e.rms_mps**2)
    if disc < 0:
        raise ConfigError(f"{scenario.source} [model_error]: the {e.length_scale_km:g} km low-pass of the truth differs "
                          f"from it by {np.sqrt(s):.3f} m/s RMS (at least {np.sqrt(s - m**2 / 4):.3f} m/s with a bias); "
                          f"{e.rms_mps} m/s cannot be reached: ask for a larger level or a shorter length_scale_km")
    return dataclasses.replace(smooth, bias_mps=float(0.5 * (m + np.sqrt(disc))))


def _lagged(scenario: Scenario, model: AnalyticField) -> AnalyticField:
    """The shortest lag (to 10 min: every 3 h, then every 10 min in the bracket) whose measured
    error reaches the scenario's RMS."""
    target = scenario.model_error.rms_mps

    def at(lag):
        return LaggedField(name=f"{scenario.name}-truth", epoch=model.epoch, base=model, lag_s=float(lag))

    for lag in _LAGS_S:
        f = at(lag)
        if measured_error_mps(scenario, f, model) >= target:
            for fine in np.arange(max(lag - 3 * 3600.0, 0.0), lag + 1.0, 600.0):
                f = at(fine)
                if measured_error_mps(scenario, f, model) >= target:
                    return f
    raise ConfigError(f"{scenario.source} [model_error]: a lagged truth reaches at most "
                      f"{measured_error_mps(scenario, f, model):.3f} m/s RMS within 30 days, not {target} m/s")


def truth_field(scenario: Scenario, model: AnalyticField | None = None) -> AnalyticField:
    """Truth = model + model error (``added``), the model's circulation later (``lagged``) or
    the real ROMS file the model is a low-pass of (``smoothed``); the model itself when the
    error RMS is 0."""
    model = model_field(scenario) if model is None else model
    if scenario.model_error.rms_mps == 0:
        return model
    if scenario.model_error.kind == "smoothed":
        return dataclasses.replace(model, name=f"{scenario.name}-truth", smooth_km=0.0, bias_mps=0.0)
    if scenario.model_error.kind == "lagged":
        return _lagged(scenario, model)
    return zoo.SumField(name=f"{scenario.name}-truth", epoch=model.epoch, fields=(model, error_field(scenario)))


def hindcast_times(start_utc: np.datetime64, end_utc: np.datetime64, step_h: float, file_hours: int) -> list[np.ndarray]:
    """Snapshot times of the model files covering [start, end]: whole files of ``file_hours``
    hours from midnight UTC, one snapshot every ``step_h`` hours, the next file's first snapshot
    repeated at the end of each so that files join without a gap."""
    step = np.timedelta64(int(round(step_h * 3600)), "s").astype("timedelta64[ns]")
    span = np.timedelta64(file_hours, "h").astype("timedelta64[ns]")
    day0 = start_utc.astype("datetime64[D]").astype("datetime64[ns]")
    k0 = int((start_utc - day0) // span)
    k1 = int((end_utc - day0) // span)
    out = []
    for k in range(k0, k1 + 1):
        t0 = day0 + k * span
        out.append(np.arange(t0, t0 + span + step, step))
    return out


def write_hindcast(scenario: Scenario, model: AnalyticField, start_utc: np.datetime64, end_utc: np.datetime64,
                   out_dir: Path) -> list[Path]:
    """Write the model as native ROMS files ``<scenario>_his_<YYYYMMDDTHH>.nc`` covering
    [``start_utc``, ``end_utc``] (one file per ``[ocean] file_hours``)."""
    o = scenario.ocean
    coast = getattr(model, "coast", None)
    bathymetry = getattr(model, "bathymetry_m", None)  # a real file's own bottom
    starts = {str(times[0].astype("datetime64[h]")).replace("-", "").replace(":", ""): times
              for times in hindcast_times(start_utc, end_utc, o.time_step_h, o.file_hours)}
    label = (f"synthetic: glider-replay simulator scenario '{scenario.name}' (seed {scenario.seed}), "
             f"{type(model).__name__} model hindcast; not real ocean-model output")
    paths = []
    for stamp, times in sorted(starts.items()):
        paths.append(write_roms(out_dir / f"{scenario.name}_his_{stamp}.nc", model, lat_range=scenario.lat_range_deg,
                                lon_range=scenario.lon_range_deg, times=times, n_levels=o.n_levels,
                                angle_deg=o.angle_deg, resolution_m=o.grid_step_km * 1e3, coast=coast, bathymetry=bathymetry,
                                synthetic=label))
    return paths
