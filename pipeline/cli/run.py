"""``python -m pipeline run [DESCRIPTOR|DIR ...]``: every stage of every deployment, incremental."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pipeline.cli import add_missions, missions_of

#: the default descriptors: ``catalog/deployments`` of the working directory
DEFAULT_CATALOG = Path("catalog") / "deployments"


class _HelpWithStages(argparse.Action):
    """``-h/--help`` of ``run``: the description ends with the registered stages, in the order they
    run (the registry is imported when the help is asked for, not when every verb's parser is built)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        from pipeline.run.registry import describe

        parser.description = f"{parser.description} Stages, in order: {describe()}."
        parser.print_help()
        parser.exit()


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "run", help="run every stage of the catalog's deployments (only what changed)", add_help=False,
        description="Reads deployment descriptors (catalog/deployments/*.toml by default) and their archives; "
                    "runs every registered stage (pipeline.run.registry) per mission or per deployment, "
                    "recomputing only what the manifest says is stale; writes OUT/<deployment>/ (tables, "
                    "replay/, reports/, replays/, manifest.json) and prints a summary. Exit status 1 when a "
                    "mission or deployment failed.")
    p.add_argument("-h", "--help", action=_HelpWithStages, help="show this help message (with the stages) and exit")
    p.add_argument("descriptors", nargs="*", type=Path, default=[DEFAULT_CATALOG],
                   help="descriptor .toml files or folders of them (default: ./catalog/deployments)")
    p.add_argument("--out", type=Path, default=None,
                   help="output folder (default: each descriptor's 'output', else ./out)")
    p.add_argument("--scheduler", default=None,
                   help="sync | threads | local | tcp://HOST:PORT (default $DASK_SCHEDULER_ADDRESS, else local)")
    add_missions(p, "only these mission ids (default: all)", several=False)
    p.add_argument("--workers", type=int, default=None, help="workers of threads/local (default: CPU count)")
    p.add_argument("--deployments-at-once", type=int, default=None, metavar="N",
                   help="deployments worked on at once on a dask cluster (default 1; more keep a large cluster "
                        "busy, see docs/scale.md)")
    p.add_argument("--wait-s", type=float, default=0.0, metavar="SECONDS",
                   help="wait this long for another run holding a deployment's lock (default: refuse at once)")
    p.add_argument("--dashboard", action="store_true",
                   help="serve the local dask cluster's dashboard on 127.0.0.1:8787 (default: none)")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from pipeline.run import run  # deferred: --help and other verbs start fast

    from pipeline.errors import ConfigError

    if args.descriptors == [DEFAULT_CATALOG] and not DEFAULT_CATALOG.is_dir():
        raise ConfigError(f"no {DEFAULT_CATALOG}/ in {Path.cwd()}: name a descriptor (glider-replay run my.toml) "
                          "or run from a folder holding catalog/deployments/")
    summary = run(args.descriptors, out=args.out, scheduler=args.scheduler, missions=missions_of(args),
                  lock_wait_s=args.wait_s, n_workers=args.workers, dashboard=args.dashboard,
                  deployments_at_once=args.deployments_at_once)
    print(summary.render(), file=sys.stdout)
    return 0 if summary.ok else 1
