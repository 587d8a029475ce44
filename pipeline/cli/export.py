"""``export DIR/NAME [--mission M]``: replay outputs -> Rerun .rrd and MCAP per mission."""

from __future__ import annotations

import argparse

from pipeline.cli import add_missions, deployment_dir, missions_of


def register(sub) -> None:
    p = sub.add_parser(
        "export", help="write a Rerun recording and an MCAP file per mission from the replay outputs",
        description="Reads DIR/NAME/replay/<mission>.parquet, <mission>.tracks.parquet and DIR/NAME/surfacings.parquet; "
                    "writes DIR/NAME/replays/<mission>.rrd (Rerun, blueprint embedded), <mission>.mcap (Foxglove) "
                    "and replays/foxglove_layout.json.")
    p.add_argument("deployment_dir", type=deployment_dir, metavar="DIR/NAME", help="deployment output directory")
    add_missions(p, "only these missions (default: every mission with a replay table)")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from pipeline.export import export  # deferred: --help and other verbs start fast

    missions = missions_of(args)
    for path in export(args.deployment_dir, missions):
        print(path)
    return 0
