"""``export DIR/NAME [--format F] [--mission M]``: replay outputs -> one file per mission and export
format (Rerun .rrd, MCAP, ...), or OG1 NetCDF per glider; the formats come from the registry
(:mod:`pipeline.export.formats`)."""

from __future__ import annotations

import argparse

from pipeline.cli import add_missions, deployment_dir, missions_of


#: the ``--format`` value of every per-mission format at once
EVERY_MISSION_FORMAT = "replays"


def register(sub) -> None:
    from pipeline.export.formats import formats

    p = sub.add_parser(
        "export", help="write one file per mission and export format (Rerun .rrd, MCAP, ...) from the replay outputs",
        description="Reads DIR/NAME/replay/<mission>.parquet, tracks/<mission>.parquet and DIR/NAME/surfacings.parquet; "
                    "writes DIR/NAME/replays/<mission><suffix> per mission and format (.rrd: Rerun, blueprint "
                    "embedded; .mcap: Foxglove, with replays/foxglove_layout.json), or netcdf/ (og1).")
    p.add_argument("deployment_dir", type=deployment_dir, metavar="DIR/NAME", help="deployment output directory")
    p.add_argument("--format", choices=(EVERY_MISSION_FORMAT, *(f.name for f in formats())), default=EVERY_MISSION_FORMAT,
                   help=f"{EVERY_MISSION_FORMAT}: every per-mission format (default: "
                        f"{', '.join(f.name for f in formats('mission'))}); "
                        + "; ".join(f"{f.name}: {f.summary}" for f in formats()))
    p.add_argument("--attr", action="append", default=[], metavar="KEY=VALUE",
                   help="og1: a global attribute the archive lacks (contributor_name, institution, wmo_identifier...)")
    add_missions(p, "only these missions (default: every mission with a replay table)")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from pipeline.export import export  # deferred: --help and other verbs start fast
    from pipeline.export.formats import get, resolve

    if args.format != EVERY_MISSION_FORMAT and get(args.format).scope == "deployment":
        bad = [a for a in args.attr if "=" not in a]
        if bad:
            raise SystemExit(f"export: --attr {bad[0]!r}: expected KEY=VALUE")
        write = resolve(get(args.format).writer)
        for path in write(args.deployment_dir, metadata=dict(a.split("=", 1) for a in args.attr)):
            print(path)
        return 0
    names = None if args.format == EVERY_MISSION_FORMAT else [args.format]
    for path in export(args.deployment_dir, missions_of(args), names):
        print(path)
    return 0
