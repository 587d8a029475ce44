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



def test_a_second_deployment_gets_the_same_figures_without_drawing_them(tmp_path, monkeypatch):
    import dataclasses

    import pipeline.reports.ukf_figures as uf
    from pipeline.reports import png

    def no_drawing(*args):
        raise AssertionError("drawn again")

    monkeypatch.setattr(png, "_SHARED", {})
    first = ukf_figures(tmp_path / "a")
    monkeypatch.setattr(uf, "_plot", no_drawing)
    second = ukf_figures(tmp_path / "b")
    assert [p.read_bytes() for p in first] == [p.read_bytes() for p in second]
    assert all(png.up_to_date(p, png.content_key(p.stem, dataclasses.asdict(uf.UkfNoise()))) for p in second)
