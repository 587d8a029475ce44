"""PNG figures keyed by their content: a figure whose inputs (data, parameters, plotting code)
are unchanged is not drawn again, so a one-mission re-run redraws only that mission's map; a
figure that is the same for every deployment (the UKF figures of a noise model) is drawn once
per process, so a run of a catalog draws it once."""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pandas as pd
from PIL import Image

from pipeline import codegraph
from pipeline.io import atomic_path, digest_json

#: PNG text field holding the content key
KEY_FIELD = "glider-replay-key"
#: the modules that draw the figures: their import closure is the code of a figure's key
DRAWING = ("pipeline.reports.figures", "pipeline.reports.ukf_figures")
#: content key -> PNG bytes of the shared figures drawn in this process
_SHARED: dict[str, bytes] = {}


@functools.cache
def _code_digest() -> str:
    return codegraph.code_digest(DRAWING)


def content_key(*parts) -> str:
    """Key of a figure: its inputs (DataFrames by content, anything else as JSON) and the code
    that draws it (the source :data:`DRAWING` reaches, :mod:`pipeline.codegraph`)."""
    def canon(x):
        if isinstance(x, pd.DataFrame):
            return digest_json(pd.util.hash_pandas_object(x, index=False).astype(str).tolist())
        return x
    return digest_json([_code_digest(), [canon(p) for p in parts]])


def up_to_date(path: Path, key: str) -> bool:
    """True when ``path`` is a PNG written by :func:`save_png` with ``key`` (a text chunk ahead
    of the image data, as :func:`save_png` writes it, is read without decoding the image)."""
    try:
        with Image.open(path) as im:
            return (im.info.get(KEY_FIELD) or im.text.get(KEY_FIELD)) == key
    except (OSError, ValueError, AttributeError):
        return False


def save_png(fig, path: Path, key: str, dpi: float | None = None) -> Path:
    """Save ``fig`` atomically as PNG with its content key, and close it."""
    import matplotlib.pyplot as plt

    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi, metadata={KEY_FIELD: key})
    plt.close(fig)
    return path


def keyed(path: Path, key: str, draw: Callable[[], Any], dpi: float | None = None, shared: bool = False) -> Path:
    """Save the figure ``draw()`` makes as ``path`` unless ``path`` already holds the figure of ``key``.

    Parameters
    ----------
    path : Path
        The PNG.
    key : str
        Its :func:`content_key`.
    draw : callable
        Makes the matplotlib figure (called only when it must be drawn).
    dpi : float, optional
        Resolution (dots per inch).
    shared : bool
        The figure of ``key`` is the same for every deployment: once drawn in this process, its
        bytes are kept and written again wherever ``key`` is asked for.

    Returns
    -------
    Path
        ``path``.
    """
    if up_to_date(path, key):
        return path
    if shared and key in _SHARED:
        with atomic_path(path) as tmp:
            tmp.write_bytes(_SHARED[key])
        return path
    save_png(draw(), path, key, dpi)
    if shared:
        _SHARED[key] = path.read_bytes()
    return path
