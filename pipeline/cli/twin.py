"""``twin --scenario NAME --model-error 0,0.05,... --out DIR``: the two-glider twin experiment."""

from __future__ import annotations

import argparse
from pathlib import Path

from pipeline.cli import float_list
from pipeline.errors import ConfigError


def register(sub) -> None:
    p = sub.add_parser(
        "twin", help="fly each mission twice (on-board vs ocean-model aiming) for each model-error level",
        description="Reads pipeline/sim/scenarios/NAME.toml (or a TOML path); writes DIR/NAME/twin/summary.csv, "
                    "summary.md (median, mean, p90 surfacing error in m and per km, per level and aiming), "
                    "surfacings.parquet (every twin surfacing) and twin.png (error against model error).")
    p.add_argument("--scenario", required=True, metavar="NAME", help="scenario name or TOML file")
    p.add_argument("--model-error", type=float_list, default=[0.0, 0.05, 0.1, 0.2, 0.3], metavar="E1,E2,...",
                   help="model-error RMS levels per component, m/s (default 0,0.05,0.1,0.2,0.3)")
    p.add_argument("--seed", type=int, default=None, metavar="N", help="noise seed (default: the scenario's seed)")
    p.add_argument("--seeds", type=int, default=1, metavar="N",
                   help="fly every level with N seeds (SEED .. SEED+N-1) for confidence intervals (default 1)")
    p.add_argument("--real", type=Path, action="append", default=[], metavar="DEPLOYMENT_DIR",
                   help="an ingested real deployment (its segments.parquet) whose navigation statistics are "
                        "written beside the twins' (repeatable)")
    p.add_argument("--methods", default=None, metavar="M1,M2,...",
                   help="aiming methods flown side by side: glider, ocean, persistence, tidal, fleet, hybrid, oracle "
                        "(default: every registered method the simulator flies)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output directory")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from pipeline.sim import load_scenario, twin  # deferred: --help and other verbs start fast

    if not args.model_error:
        raise ConfigError("twin: --model-error needs at least one level")
    from pipeline.io import read_table
    from pipeline.layout import DeploymentLayout
    from pipeline.schema import SEGMENTS

    sc = load_scenario(args.scenario)
    real = {}
    for d in args.real:
        path = DeploymentLayout(d).table(SEGMENTS)
        if not path.is_file():
            raise ConfigError(f"twin: --real {d}: no {path.name} there (give an ingested deployment directory)")
        real[Path(d).name] = read_table(path)
    methods = None if args.methods is None else [m.strip() for m in args.methods.split(",") if m.strip()]
    res = twin(sc, args.model_error, args.out, sc.seed if args.seed is None else args.seed, n_seeds=args.seeds,
               real=real, methods=methods)
    cols = ["model_error_mps", "aim_method", "n_segments", "n_seeds", "median_m", "median_ci_low_m",
            "median_ci_high_m", "p90_m", "median_m_per_km"]
    print(res.summary[cols].to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    for path in res.paths:
        print(path)
    return 0
