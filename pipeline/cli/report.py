"""``report DIR/NAME [--open]``: the paper's Tables 1-3, the figures and the HTML report of a
replayed deployment."""

from __future__ import annotations

import argparse
import sys
import webbrowser

from pipeline.cli import deployment_dir


def register(sub) -> None:
    p = sub.add_parser(
        "report", help="Tables 1-3, figures and the HTML report from the replay",
        description="Reads DIR/NAME/replay/<mission>.parquet, tracks/<mission>.parquet and aims/ (and the "
                    "deployment tables, replays/); writes DIR/NAME/reports/tables.{csv,md,tex}, reports/figures/*.png, "
                    "reports/index.html and reports/missions/<mission>.html.")
    p.add_argument("deployment_dir", type=deployment_dir, help="DIR/NAME, the deployment's output folder")
    p.add_argument("--open", action="store_true", help="open reports/index.html in the web browser afterwards")
    p.add_argument("--pair", nargs=2, action="append", default=[], metavar=("A", "B"),
                   help="also Tables 1-3's statistics for aiming methods A against B (repeatable; as [report] pairs)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pipeline.config import ReportParams
    from pipeline.reports import report

    paths = report(args.deployment_dir, params=ReportParams(pairs=tuple((a, b) for a, b in args.pair)))
    index = (args.deployment_dir / "reports" / "index.html").resolve()
    print(f"{len(paths)} files under {args.deployment_dir / 'reports'}; open {index}")
    if args.open and not webbrowser.open(index.as_uri()):
        print(f"no web browser found; open {index.as_uri()} by hand", file=sys.stderr)
    return 0
