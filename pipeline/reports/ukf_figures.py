"""Figures like the paper's Figs. 2 and 3: a downward-looking view of a 2 km sawtooth segment
with the dead-reckoning UKF's 3-sigma ellipses (attitude only; attitude + pressure)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Ellipse as EllipsePatch  # noqa: E402

from pipeline.config import PAPER_MAX_DEPTH_M, PAPER_PITCH_DEG, PAPER_SPEED_KMH, UkfNoise  # noqa: E402
from pipeline.layout import figure_file  # noqa: E402
from pipeline.reports.png import content_key, keyed  # noqa: E402

#: (file stem, pressure, report distances (m), title) of each figure
FIGURES = (
    ("ukf_fig2_attitude_only", False, (1000.0, 2000.0), "Fig. 2: attitude sensor only"),
    ("ukf_fig3_attitude_pressure", True, (500.0, 1000.0, 1500.0, 2000.0), "Fig. 3: attitude and pressure sensors"),
)


def _plot(ellipses: list, title: str, subtitle: str):
    """Top view of :class:`pipeline.replay.ukf.Ellipse` s, track heading east from the origin:
    x east (m), y north (m)."""
    fig, ax = plt.subplots(figsize=(8.0, 5.0), dpi=120)
    end = max(e.distance_m for e in ellipses)
    ax.plot([0.0, end], [0.0, 0.0], color="tab:blue", lw=1.5, label="trajectory")
    for i, e in enumerate(ellipses):
        # orientation is clockwise from the track (east here); matplotlib angles are counter-clockwise
        ax.add_patch(EllipsePatch((e.distance_m, 0.0), 2 * e.semi_major_m, 2 * e.semi_minor_m,
                                  angle=-e.orientation_deg, fill=False, ls="--", color="tab:red",
                                  label="3-sigma ellipse" if i == 0 else None))
        ax.plot(e.distance_m, 0.0, "o", color="tab:blue", ms=4, label="mean" if i == 0 else None)
        ax.annotate(f"{e.distance_m:.0f} m: {e.semi_major_m:.1f} x {e.semi_minor_m:.1f} m",
                    (e.distance_m, 0.0), xytext=(4, 6 + 12 * (i % 2)), textcoords="offset points", fontsize=7,
                    bbox={"fc": "white", "ec": "none", "alpha": 0.8, "pad": 1})
    reach = max(e.semi_major_m for e in ellipses)
    ax.set_xlim(-0.05 * end - reach * 0.2, end + reach * 1.1)
    ax.set_ylim(-1.15 * reach, 1.15 * reach)
    ax.set_aspect("equal")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_title(f"{title}\n{subtitle}", fontsize=9)
    ax.grid(True, lw=0.3)
    ax.legend(loc="lower left", fontsize=7)
    return fig


def ukf_figures(out_dir: Path, noise: UkfNoise = UkfNoise()) -> list[Path]:
    """Write the two figures as PNG into ``out_dir``.

    Parameters
    ----------
    out_dir : Path
        Folder of the figures (created when missing).
    noise : UkfNoise
        Noise model of the filter.

    Returns
    -------
    list of Path
        ``ukf_fig2_attitude_only.png``, ``ukf_fig3_attitude_pressure.png``.
    """
    out_dir = Path(out_dir)
    subtitle = (f"synthetic nominal 2 km straight segment (not a place: no coastline), {PAPER_MAX_DEPTH_M:g} m yos at "
                f"{PAPER_PITCH_DEG:g} deg, {PAPER_SPEED_KMH:g} km/h; dead-reckoning UKF (docs/ukf.md)")
    paths = []
    for stem, pressure, distances, title in FIGURES:
        def draw(pressure=pressure, distances=distances, title=title):
            from pipeline.replay.ukf import dead_reckoning_ellipses  # the filter only when drawing

            return _plot(dead_reckoning_ellipses(distances, noise=noise, pressure=pressure), title, subtitle)

        # the same noise model draws the same figure, whatever the deployment
        paths.append(keyed(figure_file(out_dir, stem), content_key(stem, dataclasses.asdict(noise)), draw, 120,
                           shared=True))
    return paths
