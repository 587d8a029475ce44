"""``view OUT [--deployment D] [--mission M] [--screenshot FILE]``: open or render a mission replay."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(sub) -> None:
    p = sub.add_parser(
        "view", help="open a mission's Rerun recording in the viewer (or render it to a PNG)",
        description="Reads OUT/<deployment>/replays/<mission>.rrd (the first one when no mission is given) and opens "
                    "the Rerun viewer on it; with --screenshot it renders the recording in a headless viewer "
                    "(1920x1080, needs mesa-vulkan-drivers) and writes the PNG FILE.")
    p.add_argument("out", type=Path, metavar="OUT", help="output dir, deployment dir or an .rrd file")
    p.add_argument("--deployment", help="deployment name under OUT")
    p.add_argument("--mission", help="mission id")
    p.add_argument("--screenshot", type=Path, metavar="FILE", help="write a PNG instead of opening a window")
    p.add_argument("--web", action="store_true",
                   help="serve Rerun's web viewer (from the installed rerun-sdk) on http://127.0.0.1:9090 instead "
                        "of opening a window (no display needed)")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from pipeline.export.view import find_recording, screenshot, view  # deferred: --help and other verbs start fast

    rrd = find_recording(args.out, args.deployment, args.mission)
    if args.screenshot:
        print(screenshot(rrd, args.screenshot))
        return 0
    return view(rrd, web=args.web)
