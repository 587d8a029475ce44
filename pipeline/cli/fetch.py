"""``fetch DIR/NAME --ocean SOURCE``: cache the ocean-model subset every mission needs."""

from __future__ import annotations

import argparse
from pathlib import Path

from pipeline.cli import add_missions, deployment_dir, missions_of
from pipeline.ocean import product


def register(sub) -> None:
    p = sub.add_parser(
        "fetch", help="fetch (once) the ocean-model currents each mission's segments need",
        description="Reads DIR/NAME/segments/<mission>.parquet and the ocean SOURCE; writes the subsets "
                    "(snapshots around each segment, its box + margin, depths below its dive) to the cache "
                    "directory as NetCDF and DIR/NAME/ocean/<mission>.json (what, from where, coverage, sha256, "
                    "per-segment coverage). A re-run reads nothing already cached.")
    p.add_argument("deployment_dir", type=deployment_dir, metavar="DIR/NAME", help="deployment output directory (after ingest)")
    p.add_argument("--ocean", required=True, metavar="SOURCE",
                   help="catalog/ocean/*.toml, a NetCDF file, glob, directory, OPeNDAP URL (url#mode=bytes for "
                        "HTTP byte ranges) or a URL/path template with {time:%%Y%%m%%d%%H}")
    p.add_argument("--kind", choices=product.names(), help="ocean product (the registered ones; default: from SOURCE)")
    p.add_argument("--cache-dir", type=Path, help="where subsets are cached (default: DIR/NAME/../_cache/ocean)")
    add_missions(p, "only these missions")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from pipeline.layout import ocean_cache_dir
    from pipeline.ocean import fetch  # deferred: --help and other verbs start fast
    from pipeline.ocean.spec import spec_from_argument

    spec = spec_from_argument(args.ocean, args.kind)
    cache = args.cache_dir or ocean_cache_dir(args.deployment_dir.parent)
    missions = missions_of(args)
    res = fetch(args.deployment_dir, spec, cache, missions)
    for mission, path in sorted(res.records.items()):
        bad = res.not_covered.get(mission, [])
        print(f"{mission}: {path}" + (f" ({len(bad)} segment(s) not covered)" if bad else ""))
    print(f"fetched {len(res.fetched)} subset(s), reused {len(res.reused)}")
    return 0
