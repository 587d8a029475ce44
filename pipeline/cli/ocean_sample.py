"""``ocean-sample SOURCE POINTS.csv OUT.csv``: currents of an ocean source along any track."""

from __future__ import annotations

import argparse
from pathlib import Path

from pipeline.errors import ConfigError

COLUMNS = ("time_utc", "lat_deg", "lon_deg", "depth_m")


def register(sub) -> None:
    p = sub.add_parser(
        "ocean-sample", help="sample an ocean source's currents at the points of a CSV file",
        description="Reads POINTS.csv with columns time_utc (ISO 8601, UTC), lat_deg, lon_deg, depth_m (positive "
                    "down) and the ocean SOURCE; writes OUT.csv: the same rows plus u_east_mps, v_north_mps (m/s; "
                    "empty where not covered) and reason (ok, land, outside_time, outside_space, below_bottom).")
    p.add_argument("source", metavar="SOURCE", help="catalog/ocean/*.toml, a NetCDF file, glob, directory or URL")
    p.add_argument("points", type=Path, metavar="POINTS.csv")
    p.add_argument("out", type=Path, metavar="OUT.csv")
    p.add_argument("--kind", choices=("roms", "depth_level", "cf"), help="product shape (default: detected)")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    import pandas as pd  # deferred: --help and other verbs start fast
    from pipeline.ocean.source import open_reader, spec_from_argument
    from pipeline.io import atomic_path

    if not args.points.is_file():
        raise ConfigError(f"{args.points} not found")
    df = pd.read_csv(args.points)
    missing = [c for c in COLUMNS if c not in df.columns]
    if missing:
        raise ConfigError(f"{args.points}: missing column(s) {missing}; need {', '.join(COLUMNS)}")
    try:
        times = pd.to_datetime(df["time_utc"], utc=True).dt.tz_localize(None).to_numpy("datetime64[ns]")
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"{args.points}: time_utc must be ISO 8601 times ({exc})") from exc
    spec = spec_from_argument(args.source, args.kind)
    reader = open_reader(spec, args.kind) if spec.location in ("file", "glob", "directory", "opendap") else None
    if reader is None:
        raise ConfigError(f"{args.source}: a {spec.location} source cannot be sampled directly; fetch it first")
    s = reader.sample(times, df["lat_deg"].to_numpy(float), df["lon_deg"].to_numpy(float),
                      df["depth_m"].to_numpy(float))
    out = df.assign(u_east_mps=s.u_east_mps, v_north_mps=s.v_north_mps, reason=s.reason_names())
    with atomic_path(args.out) as tmp:
        out.to_csv(tmp, index=False)
    print(f"{args.out}: {int(s.ok.sum())} of {len(out)} points covered")
    return 0
