"""``ocean-sample SOURCE POINTS.csv OUT.csv``: currents of an ocean source along any track."""

from __future__ import annotations

import argparse
from pathlib import Path

from pipeline.ocean import product


def register(sub) -> None:
    p = sub.add_parser(
        "ocean-sample", help="sample an ocean source's currents at the points of a CSV file",
        description="Reads POINTS.csv with columns time_utc (ISO 8601, UTC), lat_deg, lon_deg, depth_m (positive "
                    "down) and the ocean SOURCE; writes OUT.csv: the same rows plus u_east_mps, v_north_mps (m/s; "
                    "empty where not covered) and reason (ok, land, outside_time, outside_space, below_bottom, outside_depth).")
    p.add_argument("source", metavar="SOURCE", help="catalog/ocean/*.toml, a NetCDF file, glob, directory or URL")
    p.add_argument("points", type=Path, metavar="POINTS.csv")
    p.add_argument("out", type=Path, metavar="OUT.csv")
    p.add_argument("--kind", choices=product.names(), help="ocean product (the registered ones; default: detected)")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from pipeline.ocean.points import sample_csv  # deferred: --help and other verbs start fast

    s = sample_csv(args.source, args.points, args.out, args.kind)
    print(f"{args.out}: {int(s.ok.sum())} of {s.ok.size} points covered")
    return 0
