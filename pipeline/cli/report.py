"""``report DIR/NAME``: the paper's Tables 1-3 and figures of a replayed deployment."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(sub) -> None:
    p = sub.add_parser(
        "report", help="Tables 1-3 and figures from the replay",
        description="Reads DIR/NAME/replay/<mission>.parquet and DIR/NAME/tracks/<mission>.parquet; writes "
                    "DIR/NAME/reports/tables.{csv,md,tex} and DIR/NAME/reports/figures/*.png.")
    p.add_argument("deployment_dir", type=Path, help="DIR/NAME, the deployment's output folder")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pipeline.reports import report

    for path in report(args.deployment_dir):
        print(path)
    return 0
