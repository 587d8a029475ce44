"""The reliability suite prints one summary line: how many hostile cases ran and passed."""

from __future__ import annotations

_RESULTS: dict[str, bool] = {}


def pytest_runtest_logreport(report) -> None:
    if "tests/reliability/" not in report.nodeid.replace("\\", "/"):
        return
    if report.when == "call" or report.failed or (report.when == "setup" and report.skipped):
        _RESULTS[report.nodeid] = _RESULTS.get(report.nodeid, True) and report.passed


def pytest_terminal_summary(terminalreporter) -> None:
    if _RESULTS:
        terminalreporter.write_line(f"reliability: {len(_RESULTS)} cases, {sum(_RESULTS.values())} passed")
