"""``ingest``: Slocum binaries, Dockserver logs and mission files -> Parquet tables."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pipeline.cli import add_missions, missions_of

HELP = "read Slocum archives (binaries, Dockserver logs, .ma/.mi) into surfacings/segments Parquet"
DESCRIPTION = """\
Reads SOURCE files and folders (any mix): Slocum binaries .sbd .tbd .dbd .ebd .mbd .nbd and
compressed .scd .tcd .dcd .ecd .mcd .ncd (with their .cac/.ccc sensor caches), Dockserver
surface-dialog logs (*.log) and mission files (goto_l*.ma, *.mi). Writes under OUT/NAME/:
{surfacings,segments,rejects,sensors,navigation}/<mission>.parquet and the deployment tables
surfacings, segments, rejects, sensors, waypoints, settings (.parquet; columns in docs/schema.md).
Caches are searched in every --cache-dir, else beside the data (., cac/, cache/, ../cac, ...).
When caches are missing, the other files are still ingested, the files needing them are
rejects, and the command prints which caches and exits with status 2."""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("ingest", help=HELP, description=DESCRIPTION,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("sources", nargs="+", type=Path, metavar="SOURCE", help="files or folders to read")
    p.add_argument("--deployment", required=True, metavar="NAME", help="deployment name (output folder OUT/NAME)")
    p.add_argument("--out", required=True, type=Path, metavar="DIR", help="output root folder")
    p.add_argument("--cache-dir", action="append", default=[], type=Path, metavar="CAC",
                   help="folder with .cac/.ccc sensor caches (repeatable)")
    add_missions(p, "ingest only these missions")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pipeline.errors import IngestError
    from pipeline.ingest import discover, ingest

    if not discover(args.sources):
        raise IngestError(f"{', '.join(map(str, args.sources))}: no Slocum binaries, Dockserver logs (*.log) or "
                          "mission files (.ma/.mi) found; pass the folders of the glider archive")
    res = ingest(args.sources, args.deployment, args.out, cache_dirs=args.cache_dir, missions=missions_of(args))
    print(f"{res.deployment_dir}: {len(res.missions)} missions, {res.n_surfacings} surfacings, "
          f"{res.n_segments} segments, {res.n_rejects} rejects ({res.n_rejected_files} of {res.n_files} files)")
    err = res.missing_cache_error()
    if err is not None:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0
