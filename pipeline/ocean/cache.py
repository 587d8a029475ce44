"""Cached ocean subsets are verified, not trusted: each is sealed with the SHA-256 of its content
when it is written (``<file>.sha256`` beside it) and reused only while its content still has it."""

from __future__ import annotations

from pathlib import Path

from pipeline import io
from pipeline.log import get_logger

log = get_logger(__name__)


def sidecar(path: Path) -> Path:
    """Where the seal of a cached subset lies."""
    return path.with_name(path.name + ".sha256")


def seal(path: Path) -> None:
    """Record the SHA-256 of a subset just written beside it (``<file>.sha256``)."""
    io.write_json({"sha256": io.sha256_file(path)}, sidecar(path))


def verified(path: Path) -> str | None:
    """The SHA-256 of a cached subset when it exists and its content still has the SHA-256
    recorded when it was written, else None: a subset that differs (or has no record) is
    deleted, so that it is fetched again."""
    if not path.exists():
        return None
    sha = io.sha256_file(path)
    try:
        ok = io.read_json(sidecar(path)).get("sha256") == sha
    except (OSError, ValueError, AttributeError):
        ok = False
    if ok:
        return sha
    log.warning("cached ocean subset %s differs from the SHA-256 recorded when it was written "
                "(or has no record): deleted, fetched again", path)
    path.unlink(missing_ok=True)
    sidecar(path).unlink(missing_ok=True)
    return None
