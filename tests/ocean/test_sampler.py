"""``CurvilinearGrid.locate`` against independent answers: a brute-force point-in-quadrilateral
search over every cell (the edges of a bilinear cell are straight in lon/lat), and the forward
bilinear map of the cell it returns (which must give the query point back). Grids: the real TXLA
and WCOFS grids of ../shared/data/roms, and one across the antimeridian."""

from __future__ import annotations

import netCDF4
import numpy as np
import pytest

from pipeline.ocean.sampler import CurvilinearGrid
from tests.conftest import ROMS


def _real(name):
    with netCDF4.Dataset(ROMS / name) as nc:
        return np.asarray(nc["lat_rho"][:], float), np.asarray(nc["lon_rho"][:], float)


GRIDS = {
    "txla_full": lambda: _real("txla_full_grid.nc"),
    "wcofs": lambda: _real("wcofs_subset.nc"),
    "antimeridian": lambda: (lambda la, lo: (la + 0.05 * np.sin(lo), np.where(lo > 180, lo - 360, lo)))(
        *np.meshgrid(np.linspace(-10, 10, 40), np.linspace(170, 190, 50), indexing="ij")),
}


def _cells_containing(lat, lon, qlat, qlon):
    """(ny-1, nx-1) bool: cells whose quadrilateral holds the point (strictly inside its edges)."""
    ref = lon.flat[lon.size // 2]  # longitudes continuous around the grid's middle, the query on that branch
    lon, qlon = ref + ((lon - ref + 180.0) % 360.0 - 180.0), ref + ((qlon - ref + 180.0) % 360.0 - 180.0)
    corners = [(lon[:-1, :-1], lat[:-1, :-1]), (lon[:-1, 1:], lat[:-1, 1:]), (lon[1:, 1:], lat[1:, 1:]),
               (lon[1:, :-1], lat[1:, :-1])]
    side = []
    for (x0, y0), (x1, y1) in zip(corners, corners[1:] + corners[:1]):
        side.append((x1 - x0) * (qlat - y0) - (y1 - y0) * (qlon - x0))
    side = np.stack(side)
    return np.all(side > 1e-12, axis=0) | np.all(side < -1e-12, axis=0)


@pytest.mark.parametrize("name", sorted(GRIDS))
def test_locate_finds_the_cell_a_brute_force_search_finds(name):
    lat, lon = GRIDS[name]()
    grid = CurvilinearGrid(lat, lon)
    rng = np.random.default_rng(7)
    k = rng.integers(0, lat.size, 300)
    dlat, dlon = np.abs(np.diff(lat, axis=0)).mean(), np.abs((np.diff(lon, axis=1) + 180.0) % 360.0 - 180.0).mean()
    qlat = np.concatenate([lat.flat[k] + rng.normal(0, dlat, k.size), rng.uniform(lat.min() - 1, lat.max() + 1, 100)])
    qlon = np.concatenate([lon.flat[k] + rng.normal(0, dlon, k.size), rng.uniform(lon.min() - 1, lon.max() + 1, 100)])
    qlon = (qlon + 180.0) % 360.0 - 180.0
    j, i, fy, fx, inside = grid.locate(qlat, qlon)
    checked = 0
    for p in range(qlat.size):
        hits = np.argwhere(_cells_containing(lat, lon, qlat[p], qlon[p]))
        if len(hits) == 1:  # clear of every edge: exactly one cell, and locate must name it
            assert inside[p] and (j[p], i[p]) == tuple(hits[0]), (p, qlat[p], qlon[p])
            checked += 1
        elif len(hits) == 0 and not _near_a_node(lat, lon, qlat[p], qlon[p]):
            assert not inside[p], (p, qlat[p], qlon[p])
    assert checked > 250
    # the forward bilinear map of the returned cell gives the point back
    w = ((1 - fy) * (1 - fx), (1 - fy) * fx, fy * (1 - fx), fy * fx)
    ok = inside
    jj, ii = j[ok], i[ok]
    lon_c = [lon[jj, ii], lon[jj, ii + 1], lon[jj + 1, ii], lon[jj + 1, ii + 1]]
    lon_c = [qlon[ok] + ((c - qlon[ok] + 180.0) % 360.0 - 180.0) for c in lon_c]
    lat_c = [lat[jj, ii], lat[jj, ii + 1], lat[jj + 1, ii], lat[jj + 1, ii + 1]]
    back_lat = sum(wc[ok] * c for wc, c in zip(w, lat_c))
    back_lon = sum(wc[ok] * c for wc, c in zip(w, lon_c))
    np.testing.assert_allclose(back_lat, qlat[ok], atol=1e-9)
    np.testing.assert_allclose(back_lon, qlon[ok], atol=1e-9)


def _near_a_node(lat, lon, qlat, qlon, tol_deg=1e-6):
    """Whether the point lies within ``tol_deg`` of some grid node (where the edge tolerance of a
    brute-force search decides)."""
    d = np.hypot(lat - qlat, (lon - qlon + 180.0) % 360.0 - 180.0)
    return bool(d.min() < tol_deg)


def test_grid_nodes_and_edge_points_go_to_the_lower_cell():
    lat, lon = GRIDS["txla_full"]()
    grid = CurvilinearGrid(lat, lon)
    ny, nx = lat.shape
    jn, in_ = np.array([5, 100, 0, ny - 1, 7]), np.array([9, 200, 3, 4, 0])
    j, i, fy, fx, inside = grid.locate(lat[jn, in_], lon[jn, in_])
    assert inside.all()
    np.testing.assert_array_equal(j, np.clip(jn - 1, 0, ny - 2))
    np.testing.assert_array_equal(i, np.clip(in_ - 1, 0, nx - 2))
    np.testing.assert_allclose(fy, np.where(jn > 0, 1.0, 0.0), atol=1e-9)
    np.testing.assert_allclose(fx, np.where(in_ > 0, 1.0, 0.0), atol=1e-9)
    # midpoints of the edges from node (jn, in) to (jn + 1, in): the cell on the lower-i side
    jn, in_ = np.array([5, 40, 150]), np.array([9, 200, 120])
    mid_lat, mid_lon = 0.5 * (lat[jn, in_] + lat[jn + 1, in_]), 0.5 * (lon[jn, in_] + lon[jn + 1, in_])
    j, i, fy, fx, inside = grid.locate(mid_lat, mid_lon)
    assert inside.all()
    np.testing.assert_array_equal(j, jn)
    np.testing.assert_array_equal(i, in_ - 1)
    np.testing.assert_allclose(fx, 1.0, atol=1e-9)
    np.testing.assert_allclose(fy, 0.5, atol=1e-6)


def test_points_outside_or_not_finite_are_outside():
    lat, lon = GRIDS["wcofs"]()
    grid = CurvilinearGrid(lat, lon)
    q = np.array([[lat.max() + 0.5, lon.mean()], [lat.mean(), lon.min() - 0.5], [np.nan, lon.mean()],
                  [lat.mean(), np.inf]])
    *_, inside = grid.locate(q[:, 0], q[:, 1])
    assert not inside.any()


@pytest.mark.parametrize("jitter_deg", [0.005, 0.01])
def test_a_cell_is_accepted_only_where_its_inverse_converged(jitter_deg):
    """On a grid with jittered nodes (cells up to a quarter of a cell out of square), every cell
    locate returns maps back onto the point: no unconverged Newton iterate that merely fell into
    [0, 1]^2 of a cell the walk passed."""
    rng = np.random.default_rng(5)
    lon, lat = np.meshgrid(np.arange(-95.0, -88.9999, 0.04), np.arange(27.0, 30.0001, 0.04))
    lat, lon = lat + rng.normal(0, jitter_deg, lat.shape), lon + rng.normal(0, jitter_deg, lat.shape)
    qlat, qlon = rng.uniform(27.1, 29.9, 50_000), rng.uniform(-94.9, -89.1, 50_000)
    j, i, fy, fx, inside = CurvilinearGrid(lat, lon).locate(qlat, qlon)
    assert inside.mean() > 0.98
    w = ((1 - fy) * (1 - fx), (1 - fy) * fx, fy * (1 - fx), fy * fx)
    corners = [(j, i), (j, i + 1), (j + 1, i), (j + 1, i + 1)]
    back_lat = sum(wc * lat[a, b] for wc, (a, b) in zip(w, corners))
    back_lon = sum(wc * lon[a, b] for wc, (a, b) in zip(w, corners))
    miss = np.hypot(back_lat - qlat, back_lon - qlon)[inside]
    assert miss.max() < 1e-9
