"""Analytic current fields (all implement :class:`pipeline.ocean.base.OceanReader`).

Each field defines ``velocity(t_s, lat, lon, depth) -> (u_east_mps, v_north_mps)`` with ``t_s``
seconds since the field's ``epoch``, lat/lon in degrees and depth in metres (positive down, from
the sea surface). Tests sample them directly and through generated ROMS files
(:mod:`pipeline.ocean.generator`); the simulator builds its model and "truth" from them.
``on_grid(lat, lon)`` is the same field fixed on a model grid, for the generator: the eddies'
positions are computed once, and terms that decay with depth alike are summed before their decay
multiplies them (the same numbers to rounding).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from pipeline import geo
from pipeline.errors import ConfigError
from pipeline.ocean.base import AnalyticField, GridVelocity

M2_PERIOD_S = 12.4206012 * 3600.0

#: a term of a field that decays with depth as ``exp(-depth / decay_depth_m)``: (decay_depth_m,
#: ``surface(t_s) -> (u_east_mps, v_north_mps)`` at the surface, on fixed positions)
DecayingTerm = tuple[float, Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]]


def _shifted(fn, shift_s: float):
    """``fn`` of time in another epoch: ``fn(t_s + shift_s, ...)`` (``fn`` itself for no shift)."""
    return fn if shift_s == 0 else (lambda t_s, *rest: fn(t_s + shift_s, *rest))


def _plus(u, v, fu, fv):
    return (fu, fv) if u is None else (u + fu, v + fv)


def _grid_sum(terms: list[DecayingTerm], others: list[GridVelocity]) -> GridVelocity:
    """``sum(surface(t_s) * exp(-depth / d) for d, surface in terms)`` plus the ``others``: the
    terms of one decay depth are summed at the surface and multiply the decay once, and the
    others (tide, mean flow: no depth) are summed before they are added, so a 4-D grid (time,
    level, eta, xi) sees a few passes instead of several per field."""
    by_depth: dict[float, list] = {}
    for d, surface in terms:
        by_depth.setdefault(float(d), []).append(surface)

    def velocity(t_s, depth):
        depth = np.asarray(depth, float)
        u = v = None  # the others, then the decaying terms on top
        for grid in others:
            u, v = _plus(u, v, *grid(t_s, depth))
        for d, surfaces in by_depth.items():
            su = sv = None
            for surface in surfaces:
                su, sv = _plus(su, sv, *surface(t_s))
            decay = np.exp(-depth / d)
            u, v = _plus(u, v, su * decay, sv * decay)
        if u is None:
            return np.zeros(depth.shape), np.zeros(depth.shape)
        shape = np.broadcast_shapes(np.shape(u), np.shape(v))
        return np.broadcast_to(u, shape), np.broadcast_to(v, shape)

    return velocity


@dataclass
class UniformCurrent(AnalyticField):
    """The same current everywhere and always."""

    u_east_mps: float = 0.0
    v_north_mps: float = 0.0

    def velocity(self, t_s, lat, lon, depth):
        return np.full(np.shape(lat), self.u_east_mps), np.full(np.shape(lat), self.v_north_mps)


@dataclass
class ShearedCurrent(AnalyticField):
    """A horizontally uniform current that changes linearly with depth:
    ``u(depth) = u_surface_mps + u_shear_per_s * depth_m`` (same for v)."""

    u_surface_mps: float = 0.0
    v_surface_mps: float = 0.0
    u_shear_per_s: float = 0.0
    v_shear_per_s: float = 0.0

    def velocity(self, t_s, lat, lon, depth):
        d = np.asarray(depth, float)
        return self.u_surface_mps + self.u_shear_per_s * d, self.v_surface_mps + self.v_shear_per_s * d


@dataclass
class RotatingEddy(AnalyticField):
    """A Gaussian eddy: azimuthal speed ``v(r) = max_speed_mps * (r/R) * exp((1 - (r/R)^2) / 2)``
    (largest at r = R = ``radius_m``), counter-clockwise for ``max_speed_mps`` > 0 (cyclonic in
    the northern hemisphere). It decays with depth as ``exp(-depth / decay_depth_m)`` and its
    centre drifts at (``drift_east_mps``, ``drift_north_mps``)."""

    center_lat_deg: float = 33.5
    center_lon_deg: float = -118.5
    radius_m: float = 15_000.0
    max_speed_mps: float = 0.2
    decay_depth_m: float = float("inf")
    drift_east_mps: float = 0.0
    drift_north_mps: float = 0.0

    def velocity(self, t_s, lat, lon, depth, decay=None):
        """``decay``: ``exp(-depth / decay_depth_m)`` when the caller has it already (a sum of
        eddies with one decay depth computes it once: on a model grid it is most of the cost)."""
        east_m, north_m = geo.enu(self.center_lat_deg, self.center_lon_deg, lat, lon)
        x, y, amp = self._surface(t_s, east_m, north_m)
        amp = amp * (np.exp(-np.asarray(depth, float) / self.decay_depth_m) if decay is None else decay)
        return -amp * y, amp * x

    def _surface(self, t_s, east_m, north_m):
        """Position (m) from the drifted centre and the surface speed over radius (1/s)."""
        t_s = np.asarray(t_s, float)
        x = east_m - self.drift_east_mps * t_s
        y = north_m - self.drift_north_mps * t_s
        rr = (x * x + y * y) / self.radius_m**2
        return x, y, self.max_speed_mps / self.radius_m * np.exp(0.5 * (1.0 - rr))

    def decaying_terms(self, lat, lon) -> list[DecayingTerm]:
        east_m, north_m = geo.enu(self.center_lat_deg, self.center_lon_deg, lat, lon)

        def surface(t_s):
            x, y, amp = self._surface(t_s, east_m, north_m)
            return -amp * y, amp * x

        return [(self.decay_depth_m, surface)]

    def on_grid(self, lat, lon) -> GridVelocity:
        return _grid_sum(self.decaying_terms(lat, lon), [])


@dataclass
class TidalEllipse(AnalyticField):
    """A mean flow plus one tidal constituent with an elliptical current:
    ``semi_major_mps * cos(w t - phase)`` along the major axis (``inclination_deg``
    counter-clockwise from east) and ``semi_minor_mps * sin(w t - phase)`` across it (positive:
    counter-clockwise rotation). ``elevation(t_s, lat, lon)`` is the matching sea-surface height
    ``elevation_amplitude_m * cos(w t - phase)`` (m), used by the generator for ``zeta``."""

    mean_u_mps: float = 0.0
    mean_v_mps: float = 0.0
    semi_major_mps: float = 0.05
    semi_minor_mps: float = 0.02
    inclination_deg: float = 0.0
    period_s: float = M2_PERIOD_S
    phase_deg: float = 0.0
    elevation_amplitude_m: float = 0.0

    def _phase(self, t_s):
        return 2.0 * np.pi * np.asarray(t_s, float) / self.period_s - np.deg2rad(self.phase_deg)

    def velocity(self, t_s, lat, lon, depth):
        ph = self._phase(t_s)
        a, b = self.semi_major_mps * np.cos(ph), self.semi_minor_mps * np.sin(ph)
        inc = np.deg2rad(self.inclination_deg)
        u = self.mean_u_mps + a * np.cos(inc) - b * np.sin(inc)
        v = self.mean_v_mps + a * np.sin(inc) + b * np.cos(inc)
        shape = np.broadcast_shapes(np.shape(lat), np.shape(t_s))
        return np.broadcast_to(u, shape), np.broadcast_to(v, shape)

    def elevation(self, t_s, lat, lon):
        shape = np.broadcast_shapes(np.shape(lat), np.shape(t_s))
        return np.broadcast_to(self.elevation_amplitude_m * np.cos(self._phase(t_s)), shape)


@dataclass
class CorrelatedError(AnalyticField):
    """A smooth random current (a model-error field), deterministic by ``seed``.

    Random Fourier features give a stationary Gaussian field with covariance
    ``rms^2 exp(-r^2 / 2 L^2) exp(-tau^2 / 2 T^2) exp(-dz^2 / 2 D^2)`` per component
    (L = ``length_scale_m``, T = ``time_scale_s``, D = ``depth_scale_m``), mean zero and
    ``rms_mps`` standard deviation per component. Positions are metres east/north of
    (``origin_lat_deg``, ``origin_lon_deg``)."""

    rms_mps: float = 0.05
    length_scale_m: float = 20_000.0
    time_scale_s: float = 86_400.0
    depth_scale_m: float = float("inf")
    seed: int = 0
    n_modes: int = 256
    origin_lat_deg: float = 33.5
    origin_lon_deg: float = -118.5

    def __post_init__(self) -> None:
        if self.rms_mps < 0 or self.length_scale_m <= 0 or self.time_scale_s <= 0 or self.n_modes < 1:
            raise ConfigError(f"CorrelatedError: rms_mps >= 0, scales > 0 and n_modes >= 1 needed, got {self!r}")
        rng = np.random.default_rng(self.seed)
        n = self.n_modes
        # one independent set of modes per component (u, v): wavenumbers (rad/m, rad/s)
        self._k = rng.normal(size=(2, n, 2)) / self.length_scale_m
        self._w = rng.normal(size=(2, n)) / self.time_scale_s
        self._m = rng.normal(size=(2, n)) / self.depth_scale_m
        self._phi = rng.uniform(0.0, 2.0 * np.pi, size=(2, n))

    def velocity(self, t_s, lat, lon, depth):
        lat, lon, t_s, depth = np.broadcast_arrays(np.asarray(lat, float), np.asarray(lon, float),
                                                   np.asarray(t_s, float), np.asarray(depth, float))
        east_m, north_m = geo.enu(self.origin_lat_deg, self.origin_lon_deg, lat, lon)
        pts = np.stack([east_m.ravel(), north_m.ravel(), t_s.ravel(), depth.ravel()], axis=1)
        out = []
        scale = self.rms_mps * np.sqrt(2.0 / self.n_modes)
        for c in range(2):
            freq = np.concatenate([self._k[c], self._w[c][:, None], self._m[c][:, None]], axis=1)  # (n, 4)
            out.append((scale * np.cos(pts @ freq.T + self._phi[c]).sum(axis=1)).reshape(lat.shape))
        return out[0], out[1]


@dataclass
class SumField(AnalyticField):
    """The sum of fields (e.g. a model plus its error). ``elevation`` sums those that have one."""

    fields: Sequence[AnalyticField] = ()

    def velocity(self, t_s, lat, lon, depth):
        u = np.zeros(np.broadcast_shapes(np.shape(lat), np.shape(t_s)))
        v = u.copy()
        decays: dict[float, np.ndarray] = {}  # the eddies' depth decay, once per decay depth
        for f in self.fields:
            t_f = t_s + (self.epoch - f.epoch) / np.timedelta64(1, "s")
            if isinstance(f, RotatingEddy):
                decay = decays.get(f.decay_depth_m)
                if decay is None:
                    decay = decays[f.decay_depth_m] = np.exp(-np.asarray(depth, float) / f.decay_depth_m)
                fu, fv = f.velocity(t_f, lat, lon, depth, decay=decay)
            else:
                fu, fv = f.velocity(t_f, lat, lon, depth)
            if u.shape == np.broadcast_shapes(u.shape, np.shape(fu), np.shape(fv)):
                u += fu  # in place: the same sums, without a new grid-sized array per field
                v += fv
            else:
                u, v = u + fu, v + fv
        return u, v

    def on_grid(self, lat, lon) -> GridVelocity:
        terms, others = self._grid_parts(lat, lon)
        return _grid_sum(terms, others)

    def _grid_parts(self, lat, lon) -> tuple[list[DecayingTerm], list[GridVelocity]]:
        """The fields' terms that decay with depth (:meth:`decaying_terms`) and the grid
        velocities of the others, each in this field's time."""
        terms: list[DecayingTerm] = []
        others: list[GridVelocity] = []
        for f in self.fields:
            shift_s = (self.epoch - f.epoch) / np.timedelta64(1, "s")
            if hasattr(f, "decaying_terms"):
                terms += [(d, _shifted(surface, shift_s)) for d, surface in f.decaying_terms(lat, lon)]
            else:
                others.append(_shifted(f.on_grid(lat, lon), shift_s))
        return terms, others

    def elevation(self, t_s, lat, lon):
        z = np.zeros(np.broadcast_shapes(np.shape(lat), np.shape(t_s)))
        for f in self.fields:
            if hasattr(f, "elevation"):
                z = z + f.elevation(t_s + (self.epoch - f.epoch) / np.timedelta64(1, "s"), lat, lon)
        return z


@dataclass(frozen=True)
class StraightCoast:
    """A straight coastline through two points; land lies to the right looking from point 1 to
    point 2 (the default: the Southern California mainland coast from San Diego towards Point
    Mugu, land to the north-east). ``distance_m`` is the signed distance (m, positive offshore)."""

    lat1_deg: float = 32.6
    lon1_deg: float = -117.1
    lat2_deg: float = 34.1
    lon2_deg: float = -119.2

    def distance_m(self, lat, lon) -> np.ndarray:
        e2, n2 = geo.enu(self.lat1_deg, self.lon1_deg, self.lat2_deg, self.lon2_deg)
        e, n = geo.enu(self.lat1_deg, self.lon1_deg, lat, lon)
        # left of the direction 1->2 is offshore: the cross product (d x p) / |d|
        return (e2 * n - n2 * e) / np.hypot(e2, n2)

    def __call__(self, lat, lon) -> np.ndarray:
        """True on land."""
        return self.distance_m(lat, lon) < 0.0


@dataclass
class CoastalField(SumField):
    """A plausible coastal circulation for the Southern California Bight demo: a mean
    along-shore flow offshore, from the coast's point 2 towards its point 1 (equatorward for the
    default coast), and a weaker counter-current inshore, from point 1 towards point 2 (both
    decaying with depth; none when ``coast`` is None), a uniform mean flow (``mean_u_mps``, ``mean_v_mps``),
    an M2 tidal ellipse and ``n_eddies`` drifting Gaussian eddies placed by ``seed`` inside the
    box ``lat_range`` x ``lon_range``."""

    lat_range: tuple[float, float] = (32.5, 34.2)
    lon_range: tuple[float, float] = (-120.0, -117.3)
    coast: StraightCoast | None = field(default_factory=StraightCoast)
    seed: int = 0
    n_eddies: int = 4
    offshore_mps: float = 0.12
    inshore_mps: float = 0.08
    jet_width_m: float = 30_000.0
    decay_depth_m: float = 200.0
    mean_u_mps: float = 0.0
    mean_v_mps: float = 0.0

    def __post_init__(self) -> None:
        rng = np.random.default_rng(self.seed)
        eddies = [
            RotatingEddy(
                center_lat_deg=float(rng.uniform(*self.lat_range)), center_lon_deg=float(rng.uniform(*self.lon_range)),
                radius_m=float(rng.uniform(8e3, 25e3)), max_speed_mps=float(rng.choice([-1, 1]) * rng.uniform(0.05, 0.2)),
                decay_depth_m=self.decay_depth_m, drift_east_mps=float(rng.normal(0, 0.01)),
                drift_north_mps=float(rng.normal(0, 0.01)), epoch=self.epoch)
            for _ in range(self.n_eddies)
        ]
        tide = TidalEllipse(semi_major_mps=0.05, semi_minor_mps=0.015, inclination_deg=-40.0,
                            phase_deg=float(rng.uniform(0, 360)), elevation_amplitude_m=0.5, epoch=self.epoch)
        mean = UniformCurrent(u_east_mps=self.mean_u_mps, v_north_mps=self.mean_v_mps, epoch=self.epoch)
        self.fields = (*eddies, tide, mean)

    def velocity(self, t_s, lat, lon, depth):
        u, v = super().velocity(t_s, lat, lon, depth)
        if self.coast is None:
            return u, v
        speed, ex, ny = self._jet(lat, lon)
        speed = speed * np.exp(-np.asarray(depth, float) / self.decay_depth_m)
        return u + speed * ex, v + speed * ny

    def _jet(self, lat, lon):
        """The along-shore jet at the surface (m/s) and its direction (east, north components)."""
        d_m = self.coast.distance_m(lat, lon)
        # along-shore unit vector from point 1 to point 2 (poleward for the default coast)
        _, bearing = geo.inverse(self.coast.lat1_deg, self.coast.lon1_deg, self.coast.lat2_deg, self.coast.lon2_deg)
        ex, ny = np.sin(np.deg2rad(bearing)), np.cos(np.deg2rad(bearing))
        x = d_m / self.jet_width_m
        return self.inshore_mps * np.exp(-x * x) - self.offshore_mps * np.tanh(np.maximum(x - 1.0, 0.0)), ex, ny

    def _grid_parts(self, lat, lon) -> tuple[list[DecayingTerm], list[GridVelocity]]:
        terms, others = super()._grid_parts(lat, lon)
        if self.coast is not None:
            speed, ex, ny = self._jet(lat, lon)
            jet = (speed * ex, speed * ny)
            terms.append((self.decay_depth_m, lambda t_s: jet))
        return terms, others


#: field names accepted by :func:`from_options` (catalog ``[ocean.synthetic] field = ...``)
FIELDS = {"uniform": UniformCurrent, "sheared": ShearedCurrent, "eddy": RotatingEddy, "tidal": TidalEllipse,
          "coastal": CoastalField, "error": CorrelatedError}


def from_options(options: dict, *, lat_range: tuple[float, float], lon_range: tuple[float, float]) -> AnalyticField:
    """Build a field from catalog options: ``field`` (a key of :data:`FIELDS`, default
    ``coastal``), ``params`` (its constructor arguments) and ``seed``. A ``coastal`` field gets
    the box and no coast unless ``params`` give one (``coast = [[lat1, lon1], [lat2, lon2]]``, land
    to the right looking from point 1 to point 2)."""
    name = options.get("field", "coastal")
    if name not in FIELDS:
        raise ConfigError(f"synthetic ocean field {name!r} unknown; use one of {sorted(FIELDS)}")
    params = dict(options.get("params", {}))
    if "epoch" in params:
        params["epoch"] = np.datetime64(params["epoch"], "ns")
    if name in ("coastal", "error") and "seed" in options:
        params.setdefault("seed", int(options["seed"]))
    if name == "coastal":
        params.setdefault("lat_range", tuple(lat_range))
        params.setdefault("lon_range", tuple(lon_range))
        coast = params.pop("coast", None)  # [lat1, lon1, lat2, lon2] or [[lat1, lon1], [lat2, lon2]]
        params["coast"] = StraightCoast(*np.ravel(np.asarray(coast, float))) if coast else None
    try:
        return FIELDS[name](**params)
    except TypeError as exc:
        raise ConfigError(f"synthetic ocean field {name!r}: bad params {params}: {exc}") from exc
