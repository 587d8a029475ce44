"""``replay DIR/NAME``: both aiming algorithms on every segment of a deployment."""

from __future__ import annotations

import argparse
from typing import get_args

from pipeline.cli import add_missions, deployment_dir, missions_of
from pipeline.config import ReplayParams
from pipeline.types import OnboardForm


def register(sub) -> None:
    p = sub.add_parser(
        "replay", help="replay on-board and ocean-model aiming on every segment",
        description="Reads DIR/NAME/segments/<mission>.parquet (ingest), settings.parquet and the "
                    "mission's fetched ocean source (DIR/NAME/ocean/<mission>.json, or --ocean); writes "
                    "DIR/NAME/replay/<mission>.parquet (one row per segment) and DIR/NAME/tracks/<mission>.parquet.")
    p.add_argument("deployment_dir", type=deployment_dir, help="DIR/NAME, the deployment's output folder")
    add_missions(p, "only these missions (default: all)")
    p.add_argument("--ocean", metavar="SOURCE", help="ocean file to aim with instead of the fetched source")
    d = ReplayParams()
    p.add_argument("--speed-mps", type=float, default=d.speed_mps,
                   help="horizontal through-water speed U (m/s; old spelling --speed)")
    p.add_argument("--pitch-deg", type=float, default=d.pitch_deg, help="dive/climb pitch (deg; old spelling --pitch)")
    p.add_argument("--max-depth-m", type=float, default=d.default_max_depth_m,
                   help="yo depth where the segment has none (m; old spelling --max-depth)")
    p.add_argument("--form", choices=get_args(OnboardForm), default=d.onboard_form, help="on-board aiming form")
    p.add_argument("--correction", choices=("auto", "on", "off"), default="auto",
                   help="on-board current correction (auto: u_use_current_correction of the mission files)")
    p.add_argument("--whole-yos", action="store_true", help="end segments on whole yos")
    p.add_argument("--tolerance-m", type=float, default=d.tolerance_m,
                   help="A_ocean fixed-point tolerance (m; old spelling --tolerance)")
    p.add_argument("--max-iterations", type=int, default=d.max_iterations, help="A_ocean fixed-point iterations")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pipeline.replay.stage import replay

    params = ReplayParams(
        speed_mps=args.speed_mps, pitch_deg=args.pitch_deg, default_max_depth_m=args.max_depth_m,
        onboard_form=args.form,
        current_correction={"auto": None, "on": True, "off": False}[args.correction], whole_yos=args.whole_yos,
        tolerance_m=args.tolerance_m, max_iterations=args.max_iterations)
    ocean = None
    if args.ocean:
        from pipeline.ocean import open_reader

        ocean = open_reader(args.ocean)
    for path in replay(args.deployment_dir, params, missions=missions_of(args), ocean=ocean):
        print(path)
    return 0
