"""Shared fixtures: where the real data lives (``../shared/data`` beside the project)."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = (ROOT / ".." / "shared" / "data").resolve()
SLOCUM = SHARED_DATA / "slocum"
ROMS = SHARED_DATA / "roms"


@pytest.fixture(scope="session")
def shared_data() -> Path:
    if not SHARED_DATA.is_dir():
        pytest.fail(f"real data not found at {SHARED_DATA}: clone the project beside ../shared")
    return SHARED_DATA


@pytest.fixture
def toy():
    """A toy aiming method registered from outside the package (straight at W: no current
    believed), removed from the registry afterwards."""
    import numpy as np

    from pipeline import aiming
    from pipeline.aiming.base import AimingMethod, constant_current

    method = aiming.register(AimingMethod("toy", "straight at W", "black",
                                          lambda ctx: constant_current(ctx, np.zeros(ctx.n), np.zeros(ctx.n))))
    yield method
    aiming._REGISTRY.pop("toy", None)
