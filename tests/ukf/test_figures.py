"""The paper's Figs. 2 and 3 are written as PNG files."""

from __future__ import annotations

from pipeline.reports.ukf_figures import ukf_figures


def test_ukf_figures_written(tmp_path):
    paths = ukf_figures(tmp_path / "figures")
    assert [p.name for p in paths] == ["ukf_fig2_attitude_only.png", "ukf_fig3_attitude_pressure.png"]
    for p in paths:
        data = p.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    assert not list((tmp_path / "figures").glob(".*.tmp"))
