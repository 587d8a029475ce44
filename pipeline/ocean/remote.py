"""Remote ocean sources (OPeNDAP, HTTP byte ranges, Copernicus Marine): what a URL is, the
retries of remote reads with exponential backoff, and the check that a remote read did not
silently return zeros."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TypeVar

import netCDF4
import numpy as np
import xarray as xr

from pipeline.errors import FetchError
from pipeline.log import get_logger

log = get_logger(__name__)
T = TypeVar("T")

#: attempts and first delay (s) of the retries of remote reads; the delay doubles each time
RETRY_ATTEMPTS = 4
RETRY_DELAY_S = 0.25
#: seconds netCDF-C waits for a remote server's answer (its HTTP.TIMEOUT; by default it waits
#: forever on a server that accepts the connection and never answers)
REMOTE_TIMEOUT_S = 60
#: variables that can legitimately be all zeros (not taken as a failed remote read)
_MAY_BE_ZERO = ("zeta", "angle")


def is_remote(path: str) -> bool:
    """True for a URL (``scheme://...``), False for a local path."""
    return "://" in str(path)


def with_retries(fn: Callable[[], T], what: str, *, attempts: int | None = None,
                 delay_s: float | None = None) -> T:
    """Call ``fn`` up to ``attempts`` times (default :data:`RETRY_ATTEMPTS`), sleeping
    ``delay_s``, 2 ``delay_s``, ... (default :data:`RETRY_DELAY_S`) between tries; raise
    :class:`FetchError` naming ``what`` and the last error when all fail."""
    attempts = RETRY_ATTEMPTS if attempts is None else attempts
    delay_s = RETRY_DELAY_S if delay_s is None else delay_s
    last: Exception | None = None
    for attempt in range(attempts):
        try:
            return fn()
        except (OSError, RuntimeError, ValueError, KeyError) as exc:  # netCDF4 raises OSError/RuntimeError
            last = exc
            log.warning("%s: attempt %d/%d failed: %s", what, attempt + 1, attempts, exc)
            if attempt + 1 < attempts:
                time.sleep(delay_s * 2**attempt)
    raise FetchError(f"{what}: failed after {attempts} attempts ({type(last).__name__}: {last}); "
                     "check that the server or file is reachable and re-run (cached subsets are kept)")


def set_timeout() -> None:
    """Make netCDF-C give up on a remote server after :data:`REMOTE_TIMEOUT_S` seconds."""
    netCDF4.rc_set("HTTP.TIMEOUT", str(int(REMOTE_TIMEOUT_S)))


def check_remote_read(sub: xr.Dataset, paths: list[str]) -> None:
    """netCDF-C's HTTP byte-range reads return zeros, without an error, for requests that fail:
    a variable (or one time step of it) that is all zeros, or a server that no longer answers
    after the read, fails the try (OSError: retried)."""
    for name, var in sub.variables.items():
        if name in _MAY_BE_ZERO or var.size < 2 or not np.issubdtype(var.dtype, np.number):
            continue
        values = np.asarray(var.values)
        slabs = values.reshape(values.shape[0], -1) if "ocean_time" in var.dims[:1] or var.ndim > 2 else values[None]
        if np.any(np.all(slabs == 0, axis=1)):
            raise OSError(f"{name} read as all zeros from {paths[0]}: a failed remote read")
    for p in paths:  # still there after the read (the header only)
        netCDF4.Dataset(p).close()
