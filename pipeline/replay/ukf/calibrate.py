"""Fit the body-frame velocity process noise Q_v to published or observed 3-sigma ellipses.

The paper gives its sensors' accuracies but not its process noise. Q_v sets how fast the
dead-reckoning ellipse grows: body-y (unobservable) sets the cross-track semi-major axis,
body-x (and with pressure body-z) the along-track semi-minor. :func:`calibrate` fits the three
spectral densities by least squares on the log ratios model / target of every semi-axis.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from pipeline.config import UkfNoise
from pipeline.errors import ConfigError
from pipeline.config import PAPER_MAX_DEPTH_M, PAPER_PITCH_DEG, PAPER_SPEED_MPS
from pipeline.replay.ukf import Ellipse, dead_reckoning_ellipses


@dataclass(frozen=True)
class Target:
    """A published or observed 3-sigma ellipse: semi-axes (m) at an along-track distance (m)."""

    distance_m: float
    pressure: bool
    semi_major_m: float
    semi_minor_m: float


#: the paper's ten semi-axes: attitude + pressure at 500 .. 2000 m, attitude only at 2000 m
PAPER_TARGETS: tuple[Target, ...] = (
    Target(500.0, True, 72.8, 21.1),
    Target(1000.0, True, 206.0, 29.1),
    Target(1500.0, True, 378.5, 35.5),
    Target(2000.0, True, 582.6, 41.1),
    Target(2000.0, False, 582.9, 393.6),
)


@dataclass(frozen=True)
class Calibration:
    """Result of :func:`calibrate`: the fitted noise model and each target beside its model ellipse."""

    noise: UkfNoise
    targets: tuple[Target, ...]
    model: tuple[Ellipse, ...]

    @property
    def relative_errors(self) -> np.ndarray:
        """(n, 2) model / target - 1 of the semi-major and semi-minor axes."""
        return np.array([[m.semi_major_m / t.semi_major_m - 1.0, m.semi_minor_m / t.semi_minor_m - 1.0]
                         for t, m in zip(self.targets, self.model)])

    def to_dict(self) -> dict:
        return {
            "q_v_mps2_per_s": list(self.noise.q_v_mps2_per_s),
            "max_abs_relative_error": float(np.abs(self.relative_errors).max()),
            "targets": [{"distance_m": t.distance_m, "pressure": t.pressure,
                         "target_semi_major_m": t.semi_major_m, "target_semi_minor_m": t.semi_minor_m,
                         **{k: v for k, v in m.to_dict().items() if k != "distance_m"}}
                        for t, m in zip(self.targets, self.model)],
        }


def load_targets(path: str | Path) -> tuple[Target, ...]:
    """Read targets from JSON (a list of objects) or CSV, with fields distance_m, pressure
    (true/false), semi_major_m, semi_minor_m."""
    path = Path(path)
    try:
        if path.suffix.lower() == ".json":
            rows = json.loads(path.read_text())
        else:
            with open(path, newline="") as fh:
                rows = list(csv.DictReader(fh))
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{path}: cannot read calibration targets ({exc}); give a JSON list or a CSV file") from exc
    targets = []
    for i, r in enumerate(rows):
        try:
            p = r["pressure"]
            pressure = p if isinstance(p, bool) else str(p).strip().lower() in ("1", "true", "yes")
            t = Target(float(r["distance_m"]), pressure, float(r["semi_major_m"]), float(r["semi_minor_m"]))
        except (KeyError, TypeError, ValueError) as exc:
            raise ConfigError(f"{path}: target {i} needs distance_m, pressure, semi_major_m, semi_minor_m "
                              f"({exc!r})") from exc
        targets.append(t)
    return _checked(tuple(targets), str(path))


def _checked(targets: tuple[Target, ...], where: str) -> tuple[Target, ...]:
    if not targets:
        raise ConfigError(f"{where}: no calibration targets")
    for t in targets:
        if not all(math.isfinite(v) and v > 0 for v in (t.distance_m, t.semi_major_m, t.semi_minor_m)):
            raise ConfigError(f"{where}: target {t} must have finite distance and semi-axes > 0")
    return targets


def _model(targets: tuple[Target, ...], noise: UkfNoise, geometry: dict) -> list[Ellipse]:
    out: list[Ellipse | None] = [None] * len(targets)
    for pressure in (True, False):
        idx = [i for i, t in enumerate(targets) if t.pressure == pressure]
        if idx:
            for i, e in zip(idx, dead_reckoning_ellipses([targets[i].distance_m for i in idx], noise=noise,
                                                         pressure=pressure, **geometry)):
                out[i] = e
    return out  # type: ignore[return-value]


def calibrate(targets: tuple[Target, ...] = PAPER_TARGETS, *, max_depth_m: float = PAPER_MAX_DEPTH_M, pitch_deg: float = PAPER_PITCH_DEG,
              speed_mps: float = PAPER_SPEED_MPS, noise: UkfNoise = UkfNoise()) -> Calibration:
    """Fit ``noise.q_v_mps2_per_s`` (body x, y, z) to the targets; the other noise terms are kept.

    Parameters
    ----------
    targets : tuple of Target
        Ellipses to match (default: the paper's).
    max_depth_m, pitch_deg, speed_mps : float
        Segment geometry the targets were computed or observed for.
    noise : UkfNoise
        Starting point and the fixed sensor noise.

    Returns
    -------
    Calibration
        Fitted noise model and the model ellipses at the targets.
    """
    targets = _checked(tuple(targets), "calibrate")
    geometry = {"max_depth_m": max_depth_m, "pitch_deg": pitch_deg, "speed_mps": speed_mps}
    want = np.log([[t.semi_major_m, t.semi_minor_m] for t in targets])
    floor = 1e-16  # keeps the log-parameters finite when a start value is zero

    def noise_of(logq: np.ndarray) -> UkfNoise:
        return replace(noise, q_v_mps2_per_s=tuple(float(v) for v in np.exp(logq)))

    def residuals(logq: np.ndarray) -> np.ndarray:
        got = _model(targets, noise_of(logq), geometry)
        return (np.log([[e.semi_major_m, e.semi_minor_m] for e in got]) - want).ravel()

    start = np.log(np.maximum(np.asarray(noise.q_v_mps2_per_s, dtype=float), floor))
    fit = least_squares(residuals, start, diff_step=1e-3, xtol=1e-6, ftol=1e-8, max_nfev=60)
    best = noise_of(fit.x)
    return Calibration(best, targets, tuple(_model(targets, best, geometry)))
