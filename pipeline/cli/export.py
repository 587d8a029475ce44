"""``export DIR/NAME [--mission M]``: replay outputs -> Rerun .rrd and MCAP per mission."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(sub) -> None:
    p = sub.add_parser(
        "export", help="write a Rerun recording and an MCAP file per mission from the replay outputs",
        description="Reads DIR/NAME/replay/<mission>.parquet, <mission>.tracks.parquet and DIR/NAME/surfacings.parquet; "
                    "writes DIR/NAME/replays/<mission>.rrd (Rerun, blueprint embedded), <mission>.mcap (Foxglove) "
                    "and replays/foxglove_layout.json.")
    p.add_argument("deployment_dir", type=Path, metavar="DIR/NAME", help="deployment output directory")
    p.add_argument("--mission", "--missions", dest="missions", action="append", nargs="+", metavar="M",
                   help="only these missions (repeatable; default: every mission with a replay table)")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from pipeline.export import export  # deferred: --help and other verbs start fast

    missions = [m for group in args.missions for m in group] if args.missions else None
    for path in export(args.deployment_dir, missions):
        print(path)
    return 0
