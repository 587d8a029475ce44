"""The GSHHS coastline of the maps against geography known independently of the code."""

from __future__ import annotations

from pipeline.reports import coast


def test_santa_catalina_island_is_land_beside_the_demo():
    # Santa Catalina Island spans about 33.30-33.48 N, 118.30-118.61 W (USGS GNIS: West End 33.478 N
    # 118.605 W, Avalon 33.343 N 118.328 W); the box around it holds its polygon
    shapes = [p for p in coast.polygons(-118.7, 33.25, -118.25, 33.55) if p.land]
    island = [p for p in shapes if p.lon_deg.max() < -118.2 and p.lat_deg.min() > 33.2]
    assert len(island) == 1
    assert 33.25 < island[0].lat_deg.min() < 33.35 and 33.43 < island[0].lat_deg.max() < 33.52
    assert -118.65 < island[0].lon_deg.min() < -118.55 and -118.35 < island[0].lon_deg.max() < -118.25


def test_nearest_land_distances():
    # Long Beach harbour entrance (33.72 N, 118.19 W) is within a few km of the mainland coast
    near = coast.nearest_land(-118.19, 33.72)
    assert near is not None and near.distance_m < 5_000
    # the demo's first waypoint (33.35 N, 118.60 W) lies 8-16 km south-west of Catalina's coast
    near = coast.nearest_land(-118.60, 33.35)
    assert 5_000 < near.distance_m < 16_000 and 0 < near.bearing_deg < 90
    # mid-Pacific (0 N, 140 W): no land within 3 degrees
    assert coast.nearest_land(-140.0, 0.0) is None


def test_a_box_inside_a_continent_is_land():
    # central Kansas (38.5 N, 98.5 W): no coastline vertex in a 0.1 deg box, but inside North America
    shapes = coast.polygons(-98.55, 38.45, -98.45, 38.55)
    assert [p.land for p in shapes] == [True]


def _map_texts(rows, tracks):
    import matplotlib.pyplot as plt

    from pipeline.reports.figures import mission_map

    fig = mission_map(rows, tracks)
    ax = fig.axes[0]
    texts = ax.get_title(), [t.get_text() for t in ax.get_legend().get_texts()]
    plt.close(fig)
    return texts


def test_every_map_draws_a_coastline_or_says_why_not(tmp_path):
    import numpy as np

    from pipeline.testing.export_sample import write_synthetic
    from pipeline.io import read_table

    dep = tmp_path / "demo"
    mission = write_synthetic(dep, 4)
    rows = read_table(dep / "replay" / f"{mission}.parquet")
    tracks = read_table(dep / "tracks" / f"{mission}.parquet")
    title, legend = _map_texts(rows, tracks)  # beside Santa Catalina Island
    assert any(t.startswith("land: GSHHS") for t in legend) and "open sea" not in title
    assert "synthetic" in title
    assert {"GPS fixes (L, surfacing)", "A_glider", "A_ocean", "waypoint W", "replayed flight towards A_ocean",
            "UKF 3-sigma ellipse at the predicted surfacing (A_ocean)"} <= set(legend)
    for frame in (rows, tracks):  # the same mission moved to the middle of the Pacific
        for c in [c for c in frame.columns if c.endswith("lon_deg")]:
            frame[c] = frame[c] - 21.5
        for c in [c for c in frame.columns if c.endswith("lat_deg")]:
            frame[c] = frame[c] - 33.4
    assert np.isfinite(rows["start_lat_deg"]).all()
    title, legend = _map_texts(rows, tracks)
    assert "open sea: no coastline in this box (no land within 3 deg" in title
    assert not any(t.startswith("land:") for t in legend)


def test_land_across_the_dateline_is_found_from_both_sides():
    # the 180th meridian crosses Taveuni, Fiji (16.7-17.1 S, 179.85 E-179.85 W): its land is in a box on
    # either side (a polygon's wrapped longitudes span nearly 360 deg there, so no box may skip it)
    for box in ((179.85, -17.1, 180.0, -16.6), (-180.0, -17.1, -179.85, -16.6)):
        assert any(p.land for p in coast.polygons(*box))


def test_a_polygon_clipped_to_a_box_is_the_same_inside_it():
    import numpy as np

    # the mainland around Long Beach (thousands of vertices) cut to a 0.4 x 0.3 deg box
    box = (-118.4, 33.6, -118.0, 33.9)
    mainland = max((p for p in coast.polygons(*box) if p.land), key=lambda p: len(p.lon_deg))
    cut = coast.clipped(mainland, *box)
    assert 3 < len(cut.lon_deg) < len(mainland.lon_deg) and cut.level == mainland.level
    assert (cut.lon_deg >= box[0]).all() and (cut.lon_deg <= box[2]).all()
    assert (cut.lat_deg >= box[1]).all() and (cut.lat_deg <= box[3]).all()
    inside = ((mainland.lon_deg > box[0]) & (mainland.lon_deg < box[2]) & (mainland.lat_deg > box[1])
              & (mainland.lat_deg < box[3]))
    kept = set(zip(cut.lon_deg, cut.lat_deg))
    assert all(v in kept for v in zip(mainland.lon_deg[inside], mainland.lat_deg[inside]))
    rng = np.random.default_rng(0)
    for x, y in zip(rng.uniform(box[0], box[2], 200), rng.uniform(box[1], box[3], 200)):
        assert coast._contains(cut.lon_deg, cut.lat_deg, x, y) == coast._contains(mainland.lon_deg, mainland.lat_deg, x, y)
    assert coast.clipped(mainland, -130.0, 0.0, -129.0, 1.0).lon_deg.size == 0  # far from it
