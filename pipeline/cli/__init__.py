"""Command-line entry point: ``python -m pipeline <stage> ...`` / ``glider-replay <stage> ...``.

Parsing only: every verb module registers a subparser whose ``func(args) -> int`` calls the
stage functions. Errors the pipeline raises on purpose print as one message, exit status 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from pipeline import __version__
from pipeline.errors import PipelineError
from pipeline.log import setup

#: verb modules, in the order of the data flow; each has ``register(subparsers)``
VERBS = (
    "ingest", "fetch", "ocean_sample", "replay", "report", "ukf",
    "simulate", "twin", "export", "run", "view", "verify",
)


def float_list(text: str) -> list[float]:
    """argparse type of comma-separated numbers ("0,0.05,0.1")."""
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="glider-replay",
        description="Replay Slocum glider navigation with on-board and ocean-model aiming "
                    "(Smith et al., OMAE2010-29094), stage by stage.")
    parser.add_argument("--version", action="version", version=f"glider-replay {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output (-v: debug)")
    sub = parser.add_subparsers(dest="verb", required=True, metavar="STAGE")
    for name in VERBS:
        importlib.import_module(f"pipeline.cli.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    setup(args.verbose)
    try:
        return int(args.func(args) or 0)
    except PipelineError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
