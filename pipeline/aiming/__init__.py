"""Aiming methods behind one interface, found through one registry (``docs/aiming.md``).

A method is one module of this package defining ``METHOD = AimingMethod(...)``
(:class:`pipeline.aiming.base.AimingMethod`); its name in :data:`BUILTIN` (``pipeline.types.AimMethod``) is its registration
(code elsewhere may call :func:`register`). Replay aims every segment with every registered
method and writes one AIMS row per segment and method; reports and replays iterate over them.
"""

from __future__ import annotations

import importlib
from typing import get_args

from pipeline.aiming.base import Aim, AimContext, AimingMethod
from pipeline.types import AimMethod

#: the built-in methods (``pipeline.types.AimMethod``), in reporting order: the paper's two first
BUILTIN: tuple[str, ...] = get_args(AimMethod)
_REGISTRY: dict[str, AimingMethod] = {}


def register(method: AimingMethod) -> AimingMethod:
    """Add (or replace) a method; its ``name`` must be a column-safe identifier."""
    if not method.name.isidentifier():
        raise ValueError(f"aiming method name {method.name!r} must be an identifier (it names columns)")
    _REGISTRY[method.name] = method
    return method


def methods() -> tuple[AimingMethod, ...]:
    """Every registered method, the built-ins first in :data:`BUILTIN` order."""
    for name in BUILTIN:
        if name not in _REGISTRY:
            register(importlib.import_module(f"pipeline.aiming.{name}").METHOD)
    return tuple(_REGISTRY.values())


def get(name: str) -> AimingMethod:
    """The registered method ``name``."""
    found = {m.name: m for m in methods()}
    if name not in found:
        raise KeyError(f"no aiming method {name!r} (registered: {', '.join(found)})")
    return found[name]


__all__ = ["BUILTIN", "Aim", "AimContext", "AimingMethod", "get", "methods", "register"]
