"""Currents of an ocean source along any track: the ``ocean-sample`` stage."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from pipeline.errors import ConfigError, DataError
from pipeline.io import atomic_path
from pipeline.ocean.base import Sample
from pipeline.ocean.open import open_reader
from pipeline.ocean.spec import spec_from_argument
from pipeline.schema import utc_ns
from pipeline.types import OceanKind

#: columns POINTS.csv must have
COLUMNS = ("time_utc", "lat_deg", "lon_deg", "depth_m")


def sample_csv(source: str, points: Path, out: Path, kind: OceanKind | None = None) -> Sample:
    """Sample ``source`` at the rows of ``points`` and write them to ``out`` with ``u_east_mps``,
    ``v_north_mps`` (m/s; empty where not covered) and ``reason``, atomically.

    Parameters
    ----------
    source : str
        A catalog/ocean/*.toml, a NetCDF file, glob, directory or OPeNDAP URL.
    points : Path
        CSV with ``time_utc`` (ISO 8601, UTC), ``lat_deg``, ``lon_deg`` (deg), ``depth_m`` (m, down).
    out : Path
        CSV written.
    kind : {"roms", "depth_level", "cf"}, optional
        Product shape (default: detected).
    """
    if not points.is_file():
        raise DataError(f"{points} not found")
    try:
        df = pd.read_csv(points)
    except (ValueError, pd.errors.ParserError) as exc:
        raise DataError(f"{points}: not a readable CSV file ({exc})") from exc
    missing = [c for c in COLUMNS if c not in df.columns]
    if missing:
        raise DataError(f"{points}: missing column(s) {missing}; need {', '.join(COLUMNS)}")
    try:
        times = utc_ns(df["time_utc"])
    except (ValueError, TypeError) as exc:
        raise DataError(f"{points}: time_utc must be ISO 8601 times ({exc})") from exc
    try:
        lat, lon, depth = (df[c].to_numpy(float) for c in ("lat_deg", "lon_deg", "depth_m"))
    except ValueError as exc:
        raise DataError(f"{points}: lat_deg, lon_deg and depth_m must be numbers ({exc})") from exc
    spec = spec_from_argument(source, kind)
    if spec.location not in ("file", "glob", "directory", "opendap"):
        raise ConfigError(f"{source}: a {spec.location} source cannot be sampled directly; fetch it first")
    s = open_reader(spec, kind).sample(times, lat, lon, depth)
    result = df.assign(u_east_mps=s.u_east_mps, v_north_mps=s.v_north_mps, reason=s.reason_names())
    with atomic_path(out) as tmp:
        result.to_csv(tmp, index=False)
    return s
