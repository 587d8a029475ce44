"""``simulate --scenario NAME --seed N --out DIR``: a synthetic deployment archive."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(sub) -> None:
    p = sub.add_parser(
        "simulate", help="fly a scenario's virtual gliders and write a synthetic deployment archive",
        description="Reads pipeline/sim/scenarios/NAME.toml (or a TOML path); writes DIR/NAME/archive/<glider>/*.log "
                    "(Dockserver surface dialogs), DIR/NAME/archive/missions/*.ma, *.mi, DIR/NAME/ocean/*.nc "
                    "(model hindcast, native ROMS) and DIR/NAME/truth.parquet. Every file is marked synthetic.")
    p.add_argument("--scenario", required=True, metavar="NAME", help="scenario name or TOML file")
    p.add_argument("--seed", type=int, default=None, metavar="N", help="noise seed (default: the scenario's seed)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output directory")
    p.add_argument("--no-ocean", action="store_true", help="do not write the model hindcast NetCDF files")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from pipeline.sim import load_scenario, simulate  # deferred: --help and other verbs start fast

    sc = load_scenario(args.scenario)
    res = simulate(sc, sc.seed if args.seed is None else args.seed, args.out, write_ocean=not args.no_ocean)
    print(f"{res.root}: {res.n_surfacings} surfacings, {res.n_segments} segments, {len(res.logs)} logs, "
          f"{len(res.mission_files)} mission files, {len(res.ocean_files)} ocean files, truth {res.truth_path}")
    return 0
