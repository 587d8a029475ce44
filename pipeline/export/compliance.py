"""Run the IOOS compliance checker (``og:1.0`` from cc-plugin-og, ``cf:1.8``) on an export, offline.

``python -m pipeline.export.compliance FILE.nc [--out DIR]`` writes the checker's own JSON and
text reports (``<stem>.<suite>.json`` / ``.txt``, beside the file or in DIR) and prints the
failures. The only check that needs the network, ``check_variables_og1_url`` (it downloads the
NERC OG1 vocabulary), is skipped. compliance-checker and cc-plugin-og are test dependencies.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

SUITES = ("og:1.0", "cf:1.8")
#: checks that need the vocabulary server (skipped offline)
NETWORK_CHECKS = ("check_variables_og1_url",)


def check(path: Path, out_dir: Path | None = None, suites: tuple[str, ...] = SUITES) -> dict[str, list[str]]:
    """Run ``suites`` on ``path``; write their reports; return suite -> failure messages (a check
    failed: it scored below its maximum at any priority, or it raised)."""
    from compliance_checker.runner import CheckSuite, ComplianceChecker

    path = Path(path)
    out_dir = Path(out_dir or path.parent)
    out_dir.mkdir(parents=True, exist_ok=True)
    CheckSuite.load_all_available_checkers()
    failures: dict[str, list[str]] = {}
    for suite in suites:
        stem = out_dir / f"{path.stem}.{suite.replace(':', '-')}"
        for fmt in ("json", "text"):
            ComplianceChecker.run_checker(str(path), [suite], 1, "strict", skip_checks=list(NETWORK_CHECKS),
                                          output_filename=f"{stem}.{'txt' if fmt == 'text' else fmt}",
                                          output_format=fmt)
        report = json.loads(Path(f"{stem}.json").read_text())[suite]
        bad = [f"{r['name']}: {'; '.join(r['msgs'])}" for r in report["all_priorities"]
               if r["value"][0] < r["value"][1]]
        bad += [f"{name}: raised {err}" for name, err in (report.get("errors") or {}).items()]
        failures[suite] = bad
    return failures


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m pipeline.export.compliance", description=__doc__)
    p.add_argument("files", nargs="+", type=Path)
    p.add_argument("--out", type=Path, help="report folder (default: beside each file)")
    p.add_argument("--suite", action="append", help=f"checker suite (repeatable; default: {', '.join(SUITES)})")
    args = p.parse_args(argv)
    status = 0
    for f in args.files:
        for suite, bad in check(f, args.out, tuple(args.suite or SUITES)).items():
            print(f"{f.name} {suite}: {'pass' if not bad else f'{len(bad)} failed'}")
            for b in bad:
                print(f"  {b}")
            status |= bool(bad)
    return status


if __name__ == "__main__":
    sys.exit(main())
