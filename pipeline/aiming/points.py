"""Each registered method's values per replay row, for the outputs drawn from the registry
(report figures and tables, Rerun and MCAP replays; ``docs/aiming.md``).

A method's value of an AIMS column ``<head>_<rest>`` (``aim_lat_deg``, ``range_m``,
``bearing_deg``, ...) is read from the REPLAY column ``<head>_<method>_<rest>`` where the replay has
one (the paper's ``glider`` and ``ocean``: ``aim_glider_lat_deg``, ``range_ocean_m``), else from the
method's AIMS rows matched on (mission, segment_id). Every other method therefore needs only its
registration and its AIMS rows to appear in every output.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from pipeline.aiming import AimingMethod, methods

#: the status of a replay row that a method has no AIMS row for
NO_AIM = "no_aim"


def wide_column(method: str, column: str) -> str:
    """The REPLAY column holding ``method``'s AIMS ``column``: ``aim_lat_deg`` -> ``aim_glider_lat_deg``."""
    head, _, rest = column.partition("_")
    return f"{head}_{method}_{rest}"


def _rows(replay: pd.DataFrame, aims: pd.DataFrame | None, method: str) -> tuple[pd.DataFrame, np.ndarray]:
    """The method's AIMS rows and, per replay row, the index of its row there (-1: none)."""
    if aims is None or aims.empty:
        return pd.DataFrame(), np.full(len(replay), -1)
    own = aims[aims["method"] == method]
    key = pd.MultiIndex.from_arrays([own["mission"].astype(str), own["segment_id"].astype(np.int64)])
    at = key.get_indexer(pd.MultiIndex.from_arrays([replay["mission"].astype(str),
                                                    replay["segment_id"].astype(np.int64)]))
    return own, at


def has_values(replay: pd.DataFrame, aims: pd.DataFrame | None, method: str) -> bool:
    """True when the replay has the method's wide columns or the AIMS table has rows of it."""
    return wide_column(method, "aim_lat_deg") in replay.columns or (
        aims is not None and bool((aims["method"] == method).any()))


def values(replay: pd.DataFrame, aims: pd.DataFrame | None, method: str, column: str) -> np.ndarray:
    """The method's ``column`` (an AIMS float column) per replay row; NaN where it has none."""
    wide = wide_column(method, column)
    if wide in replay.columns:
        return replay[wide].to_numpy(float)
    own, at = _rows(replay, aims, method)
    out = np.full(len(replay), np.nan)
    if len(own):
        out[at >= 0] = own[column].to_numpy(float)[at[at >= 0]]
    return out


def status(replay: pd.DataFrame, aims: pd.DataFrame | None, method: str) -> np.ndarray:
    """The method's AIMS ``status`` per replay row (:data:`NO_AIM` where it has no row; ``ok`` for
    a method known only from its REPLAY columns, whose flags and values say the rest)."""
    own, at = _rows(replay, aims, method)
    if not len(own):
        known = wide_column(method, "aim_lat_deg") in replay.columns
        return np.full(len(replay), "ok" if known else NO_AIM, dtype=object)
    out = np.full(len(replay), NO_AIM, dtype=object)
    out[at >= 0] = own["status"].to_numpy(object)[at[at >= 0]]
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
    from matplotlib.colors import CSS4_COLORS, to_rgb

    target = np.asarray(rgb[:3], float) / 255.0
    return min(CSS4_COLORS, key=lambda name: float(np.sum((np.asarray(to_rgb(CSS4_COLORS[name])) - target) ** 2)))


__all__ = ["NO_AIM", "aim_points", "color_name", "drawn", "has_values", "hex_color", "rgb_hex", "rgba", "status", "values",
           "wide_column"]
