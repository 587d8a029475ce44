"""Command-line entry point: ``python -m pipeline <stage> ...`` / ``glider-replay <stage> ...``.

Parsing only: every verb module registers a subparser whose ``func(args) -> int`` calls the
stage functions. Errors the pipeline raises on purpose print as one message, exit status 2.
"""

from __future__ import annotations

import argparse
import difflib
import importlib
import sys
from pathlib import Path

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


#: old option spellings kept for one release -> their new names (a note says so when used)
DEPRECATED = {"--speed": "--speed-mps", "--pitch": "--pitch-deg", "--max-depth": "--max-depth-m",
              "--tolerance": "--tolerance-m", "--wait": "--wait-s"}


def add_missions(parser: argparse.ArgumentParser, help: str, several: bool = True) -> None:
    """The one mission option of every verb: ``--mission M`` (repeatable, or ``--missions``),
    each value one id or a comma list (``--mission a,b --mission c``); with ``several`` also
    several ids after one flag (``--mission a b``, the old spelling; not where positional
    arguments of any number follow)."""
    parser.add_argument("--mission", "--missions", dest="missions", action="append", nargs="+" if several else 1,
                        metavar="M", help=f"{help} (repeatable; comma lists too)")


def missions_of(args: argparse.Namespace) -> list[str] | None:
    """The mission ids of :func:`add_missions` (None: every mission)."""
    if not args.missions:
        return None
    return [m for group in args.missions for value in group for m in value.split(",") if m]


def _renamed(argv: list[str]) -> list[str]:
    """``argv`` with the deprecated option spellings replaced, and a note on stderr for each."""
    out = []
    for a in argv:
        name, eq, value = a.partition("=")
        if name in DEPRECATED:
            print(f"note: {name} is deprecated and will be removed; use {DEPRECATED[name]}", file=sys.stderr)
            a = DEPRECATED[name] + eq + value
        out.append(a)
    return out


def deployment_dir(text: str) -> Path:
    """argparse type of a deployment's output folder DIR/NAME; an output root (``out``) or a
    missing folder is an error naming the folder the user probably meant (``out/demo``)."""
    from pipeline.layout import DeploymentLayout  # deferred: --help starts fast

    path = Path(text)
    if DeploymentLayout(path).is_deployment():
        return path
    inside = sorted(p for p in path.glob("*/") if DeploymentLayout(p).is_deployment()) if path.is_dir() else []
    if inside:
        raise argparse.ArgumentTypeError(
            f"{path} is an output root, not a deployment folder; did you mean {' or '.join(map(str, inside))}?")
    if not path.is_dir():
        near = [p for p in (path.parent.glob("*/") if path.parent.is_dir() else [])
                if difflib.get_close_matches(path.name, [p.name], n=1, cutoff=0.6)]
        hint = f"; did you mean {near[0]}?" if near else " (run the ingest stage first: it writes DIR/NAME)"
        raise argparse.ArgumentTypeError(f"no such deployment folder {path}{hint}")
    return path


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="glider-replay",
        description="Replay Slocum glider navigation with on-board and ocean-model aiming "
                    "(Smith et al., OMAE2010-29094), stage by stage.")
    parser.add_argument("--version", action="version", version=f"glider-replay {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0,
                        help="more console output (-v: every INFO line of the stages, -vv: everything); anywhere "
                             "on the line")
    parser.add_argument("-q", "--quiet", action="store_true", help="only errors and the result; anywhere on the line")
    sub = parser.add_subparsers(dest="verb", required=True, metavar="STAGE")
    for name in VERBS:
        importlib.import_module(f"pipeline.cli.{name}").register(sub)
    return parser


def _global_flags(argv: list[str]) -> tuple[list[str], int, bool]:
    """Take -v/-vv/--verbose and -q/--quiet from anywhere on the line (before a ``--``)."""
    rest, verbose, quiet = [], 0, False
    for i, a in enumerate(argv):
        if a == "--":
            rest += argv[i:]
            break
        if a == "--verbose" or (a.startswith("-v") and a[1:] == "v" * (len(a) - 1)):
            verbose += 1 if a == "--verbose" else len(a) - 1
        elif a in ("-q", "--quiet"):
            quiet = True
        else:
            rest.append(a)
    return rest, verbose, quiet


def _verb_typo(parser: argparse.ArgumentParser, argv: list[str]) -> str | None:
    """The message for an unknown verb, naming the nearest one."""
    verb = next((a for a in argv if not a.startswith("-")), None)
    choices = next(a.choices for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    if verb is None or verb in choices:
        return None
    near = difflib.get_close_matches(verb, list(choices), n=1, cutoff=0.5)
    hint = f"; did you mean '{near[0]}'?" if near else f" (verbs: {', '.join(choices)})"
    return f"unknown verb '{verb}'{hint}"


def main(argv: list[str] | None = None) -> int:
    argv, verbose, quiet = _global_flags(_renamed(list(sys.argv[1:] if argv is None else argv)))
    parser = build_parser()
    typo = _verb_typo(parser, argv)
    if typo:
        parser.print_usage(sys.stderr)
        print(f"glider-replay: error: {typo}", file=sys.stderr)
        return 2
    args = parser.parse_args(argv)
    setup(verbose + args.verbose, quiet or args.quiet)
    try:
        return int(args.func(args) or 0)
    except PipelineError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
