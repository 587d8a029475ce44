"""Logging and progress bars: what was done and skipped goes to stderr."""

from __future__ import annotations

import logging
import sys
from collections.abc import Iterable, Iterator
from typing import TypeVar

from tqdm import tqdm

T = TypeVar("T")


def get_logger(name: str) -> logging.Logger:
    return logging.getLogger(name)


def setup(verbose: int = 0) -> None:
    level = logging.WARNING - 10 * min(verbose + 1, 2)  # default INFO, -v DEBUG
    logging.basicConfig(level=level, stream=sys.stderr, format="%(levelname)s %(name)s: %(message)s", force=True)


def progress(items: Iterable[T], desc: str, total: int | None = None, unit: str = "it") -> Iterator[T]:
    """A progress bar on stderr (silent when stderr is not a terminal)."""
    return iter(tqdm(items, desc=desc, total=total, unit=unit, file=sys.stderr,
                     disable=not sys.stderr.isatty(), leave=False))
