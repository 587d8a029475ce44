"""``ukf``: the dead-reckoning UKF's 3-sigma ellipses of a straight sawtooth segment, or
``--calibrate``: fit the velocity process noise to published / observed ellipses."""

from __future__ import annotations

import argparse
import json
from dataclasses import replace

from pipeline.cli import float_list
from pipeline.config import PAPER_MAX_DEPTH_M, PAPER_PITCH_DEG, PAPER_SPEED_KMH, PAPER_SPEED_MPS, UkfNoise
from pipeline.errors import ConfigError

HELP = "3-sigma dead-reckoning ellipses of a sawtooth segment (paper Figs. 2-3), or fit the UKF noise"
DESCRIPTION = """\
Reads nothing; writes to stdout. Flies a straight sawtooth segment (--max-depth-m, --pitch-deg,
--speed-mps: horizontal through-water speed) for --distance-m metres with the dead-reckoning UKF
(attitude sensor at 5 Hz, plus the pressure sensor at 1 Hz unless --no-pressure) and prints the
3-sigma horizontal ellipse (semi-major, semi-minor axes in m, orientation of the major axis in
deg clockwise from the track, area in m^2) at each --report-at distance (default: quarters of
--distance-m). --json prints {"pressure", "ellipses": [...]}.
With --calibrate, fits the body-frame velocity process noise Q_v (x, y, z) to the targets of
--targets FILE (JSON list / CSV of distance_m, pressure, semi_major_m, semi_minor_m; default:
the paper's ten semi-axes) for the given geometry and prints the fit."""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("ukf", help=HELP, description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--distance-m", type=float, default=2000.0, help="along-track distance to fly (m; default 2000)")
    p.add_argument("--max-depth-m", type=float, default=PAPER_MAX_DEPTH_M,
                   help=f"yo depth (m; default {PAPER_MAX_DEPTH_M:g})")
    p.add_argument("--pitch-deg", type=float, default=PAPER_PITCH_DEG,
                   help=f"dive and climb pitch (deg; default {PAPER_PITCH_DEG:g})")
    p.add_argument("--speed-mps", type=float, default=PAPER_SPEED_MPS,
                   help=f"horizontal through-water speed (m/s; default {PAPER_SPEED_MPS:.4f} = {PAPER_SPEED_KMH:g} km/h)")
    p.add_argument("--no-pressure", dest="pressure", action="store_false", help="attitude sensor only (paper Fig. 2)")
    p.add_argument("--report-at", type=float_list, metavar="D1,D2,...", help="distances (m) of the ellipses")
    p.add_argument("--q-v", type=float_list, metavar="QX,QY,QZ",
                   help="body-frame velocity process noise ((m/s)^2/s; default: the [ukf] defaults)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--calibrate", action="store_true", help="fit Q_v to --targets (default: the paper's ellipses)")
    p.add_argument("--targets", metavar="FILE", help="calibration targets (.json or .csv)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pipeline.replay.ukf import dead_reckoning_ellipses

    noise = UkfNoise()
    if args.q_v is not None:
        if len(args.q_v) != 3:
            raise ConfigError(f"--q-v needs 3 values (body x, y, z), got {args.q_v!r}")
        noise = replace(noise, q_v_mps2_per_s=tuple(args.q_v))
    geometry = {"max_depth_m": args.max_depth_m, "pitch_deg": args.pitch_deg, "speed_mps": args.speed_mps}
    if args.calibrate:
        return _calibrate(args, noise, geometry)
    if args.targets:
        raise ConfigError("--targets is the input of --calibrate; add --calibrate")
    if not args.distance_m > 0:
        raise ConfigError(f"--distance-m must be > 0 m, got {args.distance_m!r}")
    report = args.report_at or [args.distance_m * f for f in (0.25, 0.5, 0.75, 1.0)]
    if any(not 0 < d <= args.distance_m for d in report):
        raise ConfigError(f"--report-at distances must lie in (0, --distance-m = {args.distance_m:g}] m, got {report!r}")
    ellipses = dead_reckoning_ellipses(report, noise=noise, pressure=args.pressure, **geometry)
    if args.json:
        print(json.dumps({"pressure": bool(args.pressure), "ellipses": [e.to_dict() for e in ellipses]}, indent=2))
        return 0
    print(f"3-sigma dead-reckoning ellipses ({'attitude + pressure' if args.pressure else 'attitude only'}; "
          f"{args.max_depth_m:g} m yos at {args.pitch_deg:g} deg, {args.speed_mps:.4f} m/s)")
    print(f"{'distance_m':>11} {'semi_major_m':>13} {'semi_minor_m':>13} {'orientation_deg':>16} {'area_m2':>12}")
    for e in ellipses:
        print(f"{e.distance_m:11.1f} {e.semi_major_m:13.1f} {e.semi_minor_m:13.1f} {e.orientation_deg:16.1f} "
              f"{e.area_m2:12.0f}")
    return 0


def _calibrate(args: argparse.Namespace, noise: UkfNoise, geometry: dict) -> int:
    from pipeline.replay.ukf.calibrate import PAPER_TARGETS, calibrate, load_targets

    targets = load_targets(args.targets) if args.targets else PAPER_TARGETS
    cal = calibrate(targets, noise=noise, **geometry)
    if args.json:
        print(json.dumps(cal.to_dict(), indent=2))
        return 0
    qx, qy, qz = cal.noise.q_v_mps2_per_s
    print(f"fitted q_v_mps2_per_s = [{qx:.4g}, {qy:.4g}, {qz:.4g}]  ((m/s)^2/s, body x, y, z)")
    print(f"{'distance_m':>11} {'pressure':>8} {'target a':>9} {'model a':>9} {'target b':>9} {'model b':>9}")
    for t, m in zip(cal.targets, cal.model):
        print(f"{t.distance_m:11.1f} {str(t.pressure):>8} {t.semi_major_m:9.1f} {m.semi_major_m:9.1f} "
              f"{t.semi_minor_m:9.1f} {m.semi_minor_m:9.1f}")
    print(f"largest relative error: {abs(cal.relative_errors).max():.2%}")
    return 0
