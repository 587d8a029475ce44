"""``export DIR/NAME [--mission M]``: replay outputs -> Rerun .rrd and MCAP per mission."""

from __future__ import annotations

import argparse

from pipeline.cli import add_missions, deployment_dir, missions_of


def register(sub) -> None:
    p = sub.add_parser(
        "export", help="write a Rerun recording and an MCAP file per mission from the replay outputs",
        description="Reads DIR/NAME/replay/<mission>.parquet, tracks/<mission>.parquet and DIR/NAME/surfacings.parquet; "
                    "writes DIR/NAME/replays/<mission>.rrd (Rerun, blueprint embedded), <mission>.mcap (Foxglove) "
                    "and replays/foxglove_layout.json.")
    p.add_argument("deployment_dir", type=deployment_dir, metavar="DIR/NAME", help="deployment output directory")
    p.add_argument("--format", choices=("replays", "og1"), default="replays",
                   help="replays: .rrd + .mcap per mission (default); og1: netcdf/<glider>_<start>_R.nc (OceanGliders "
                        "OG1 1.0 trajectory with the per-segment replay results) and "
                        "netcdf/<glider>_depth_averaged_current.nc (IOOS Glider DAC u/v) per glider")
    p.add_argument("--attr", action="append", default=[], metavar="KEY=VALUE",
                   help="og1: a global attribute the archive lacks (contributor_name, institution, wmo_identifier...)")
    add_missions(p, "only these missions (default: every mission with a replay table)")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from pipeline.export import export, export_og1  # deferred: --help and other verbs start fast

    if args.format == "og1":
        bad = [a for a in args.attr if "=" not in a]
        if bad:
            raise SystemExit(f"export: --attr {bad[0]!r}: expected KEY=VALUE")
        for path in export_og1(args.deployment_dir, metadata=dict(a.split("=", 1) for a in args.attr)):
            print(path)
        return 0
    missions = missions_of(args)
    for path in export(args.deployment_dir, missions):
        print(path)
    return 0
