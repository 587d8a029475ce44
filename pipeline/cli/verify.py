"""``verify OUT``: `rerun rrd verify` / `rerun mcap check --full` on every replay file."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pipeline.errors import ExportError


def register(sub) -> None:
    p = sub.add_parser(
        "verify", help="check every export file (.rrd, .mcap, ...) with its format's verifier",
        description="Reads every replays/<mission><suffix> of a registered export format under OUT (or the files "
                    "given) and checks each with its format's verifier (`rerun rrd verify`, `rerun mcap check "
                    "--full`); writes nothing. Exit status 1 when a file fails.")
    p.add_argument("paths", type=Path, nargs="+", metavar="OUT", help="output dir, deployment dir or replay files")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from pipeline.export import replay_files, verify  # deferred: --help and other verbs start fast
    from pipeline.export.formats import formats

    files = [f for p in args.paths for f in ([p] if p.is_file() else replay_files(p))]
    if not files:
        kinds = " or ".join(f"*{f.suffix}" for f in formats("mission"))
        raise ExportError(f"no replays/{kinds} under {', '.join(map(str, args.paths))}; "
                          "run `python -m pipeline export DIR/DEPLOYMENT` first")
    problems = verify(files)
    for msg in problems:
        print(msg, file=sys.stderr)
    print(f"{len(files) - len(problems)} of {len(files)} replay files passed")
    return 1 if problems else 0
