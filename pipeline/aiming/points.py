"""Each registered method's values per replay row, for the outputs drawn from the registry
(report figures and tables, Rerun and MCAP replays; ``docs/aiming.md``).

A method's value of an AIMS column ``<head>_<rest>`` (``aim_lat_deg``, ``range_m``,
``bearing_deg``, ...) is read from the REPLAY column ``<head>_<method>_<rest>`` where the replay has
one (the paper's ``glider`` and ``ocean``: ``aim_glider_lat_deg``, ``range_ocean_m``), else from the
method's AIMS rows matched on (mission, segment_id). Every other method therefore needs only its
registration and its AIMS rows to appear in every output.
"""

from __future__ import annotations

import functools

import numpy as np
import pandas as pd

from pipeline.aiming import AimingMethod, methods

#: the status of a replay row that a method has no AIMS row for
NO_AIM = "no_aim"


def wide_column(method: str, column: str) -> str:
    """The REPLAY column holding ``method``'s AIMS ``column``: ``aim_lat_deg`` -> ``aim_glider_lat_deg``."""
    head, _, rest = column.partition("_")
    return f"{head}_{method}_{rest}"


def _rows(replay: pd.DataFrame, aims: pd.DataFrame | None, method: str) -> np.ndarray:
    """Per replay row, the position in ``aims`` of the method's row for it (-1: none). Matched
    on (mission, segment_id) in plain Python: the tables are a mission's or a deployment's, and
    pandas' index machinery costs more than the match (it ran per value drawn)."""
    if aims is None or aims.empty:
        return np.full(len(replay), -1, dtype=np.int64)
    own = np.flatnonzero(aims["method"].to_numpy(dtype=object) == method)
    keys = zip(aims["mission"].astype(str).to_numpy(dtype=object)[own].tolist(),
               aims["segment_id"].to_numpy(np.int64)[own].tolist())
    where = dict(zip(keys, own.tolist()))
    if len(where) < len(own):
        raise ValueError(f"the AIMS table has more than one row of method {method!r} for a (mission, segment_id)")
    wanted = zip(replay["mission"].astype(str).to_numpy(dtype=object).tolist(),
                 replay["segment_id"].to_numpy(np.int64).tolist())
    return np.fromiter((where.get(k, -1) for k in wanted), np.int64, len(replay))


def has_values(replay: pd.DataFrame, aims: pd.DataFrame | None, method: str) -> bool:
    """True when the replay has the method's wide columns or the AIMS table has rows of it."""
    return wide_column(method, "aim_lat_deg") in replay.columns or (
        aims is not None and bool((aims["method"] == method).any()))


def values(replay: pd.DataFrame, aims: pd.DataFrame | None, method: str, column: str) -> np.ndarray:
    """The method's ``column`` (an AIMS float column) per replay row; NaN where it has none."""
    wide = wide_column(method, column)
    if wide in replay.columns:
        return replay[wide].to_numpy(float)
    at = _rows(replay, aims, method)
    out = np.full(len(replay), np.nan)
    if (at >= 0).any():
        out[at >= 0] = aims[column].to_numpy(float)[at[at >= 0]]
    return out


def status(replay: pd.DataFrame, aims: pd.DataFrame | None, method: str) -> np.ndarray:
    """The method's AIMS ``status`` per replay row (:data:`NO_AIM` where it has no row; ``ok`` for
    a method known only from its REPLAY columns, whose flags and values say the rest)."""
    if aims is None or not (aims["method"] == method).any():
        known = wide_column(method, "aim_lat_deg") in replay.columns
        return np.full(len(replay), "ok" if known else NO_AIM, dtype=object)
    at = _rows(replay, aims, method)
    out = np.full(len(replay), NO_AIM, dtype=object)
    out[at >= 0] = aims["status"].to_numpy(object)[at[at >= 0]]
    return out


def drawn(replay: pd.DataFrame, aims: pd.DataFrame | None) -> tuple[AimingMethod, ...]:
    """The registered methods that have values for these replay rows, in registry order."""
    return tuple(m for m in methods() if has_values(replay, aims, m.name))


def aim_points(replay: pd.DataFrame, aims: pd.DataFrame | None) -> list[tuple[AimingMethod, np.ndarray, np.ndarray]]:
    """(method, aim latitude, aim longitude) per replay row (deg), for every method :func:`drawn`."""
    return [(m, values(replay, aims, m.name, "aim_lat_deg"), values(replay, aims, m.name, "aim_lon_deg"))
            for m in drawn(replay, aims)]


def rgba(color: str, alpha: float = 1.0) -> tuple[int, int, int, int]:
    """A registered colour (any matplotlib colour: ``tab:blue``, ``black``, ``#1f77b4``) as 0-255 RGBA."""
    from matplotlib.colors import to_rgb

    return (*(int(round(255 * c)) for c in to_rgb(color)), int(round(255 * alpha)))


def hex_color(color: str, lighten: float = 0.0) -> str:
    """``#rrggbb`` of a registered colour, mixed with white by the fraction ``lighten``."""
    return rgb_hex(tuple(int(round(c + (255 - c) * lighten)) for c in rgba(color)[:3]))


def rgb_hex(rgb) -> str:
    """``#rrggbb`` of a 0-255 RGB(A) colour."""
    return "#" + "".join(f"{int(c):02x}" for c in rgb[:3])


def color_name(rgb) -> str:
    """The CSS colour name nearest to a 0-255 RGB(A) colour (a legend for viewers that draw text
    in one colour, such as Rerun's text view)."""
    return _nearest_css(tuple(float(c) for c in rgb[:3]))


@functools.cache
def _nearest_css(rgb: tuple[float, float, float]) -> str:
    from matplotlib.colors import CSS4_COLORS, to_rgb

    target = np.asarray(rgb, float) / 255.0
    return min(CSS4_COLORS, key=lambda name: float(np.sum((np.asarray(to_rgb(CSS4_COLORS[name])) - target) ** 2)))


__all__ = ["NO_AIM", "aim_points", "color_name", "drawn", "has_values", "hex_color", "rgb_hex", "rgba", "status", "values",
           "wide_column"]
