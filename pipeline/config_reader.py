"""The one reader of configuration files: TOML (deployment descriptors, ocean descriptors,
simulator scenarios) read once here and mapped onto the typed dataclasses of
:mod:`pipeline.config` and their callers', with every key checked (unknown keys, types, ranges,
allowed roots of what is written) and every error a :class:`~pipeline.errors.ConfigError`
naming the file and the key.

* :func:`read_toml`: the file, parsed (the only ``tomllib`` call of the package);
* :class:`ConfigReader`: values of one file's tables: paths (relative to the file's folder,
  written ones confined to the allowed roots), strings, dataclass fields by the type of their
  defaults (:meth:`ConfigReader.fields`);
* :func:`take` / :func:`no_extra`: keys popped from a table by type, then none may be left;
* :func:`ocean_spec`: an ``[ocean]`` table as an :class:`~pipeline.config.OceanSourceSpec`, the
  same for the catalog's descriptors and for ``--ocean FILE.toml``.
"""

from __future__ import annotations

import dataclasses
import os
import tomllib
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any, get_args

from pipeline import PROJECT_ROOT
from pipeline.config import SYNTHETIC_KEYS, OceanSourceSpec
from pipeline.errors import ConfigError
from pipeline.types import OceanLocation


def read_toml(path: Path, what: str) -> dict[str, Any]:
    """The parsed content of the TOML file ``path`` (a ``what``: "descriptor", "scenario" ...)."""
    try:
        return tomllib.loads(Path(path).read_text())
    except FileNotFoundError:
        raise ConfigError(f"{path}: {what} not found") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}; fix the syntax") from None


class ConfigReader:
    """Values of the tables of one configuration file (``path``; relative paths in it start at
    ``base``, its folder by default); errors name the file and the key."""

    def __init__(self, path: Path | str, base: Path | None = None):
        self.path = path
        self.base = base if base is not None else Path(path).parent

    def fail(self, key: str, problem: str) -> ConfigError:
        return ConfigError(f"{self.path}: key '{key}': {problem}")

    def path_of(self, key: str, value: Any, *, write: bool | list[Path] = False, must_exist: bool = True,
                kind: str = "path") -> Path:
        """An absolute path from a value; ``write``: it must lie under the file's folder, the
        project root or the working directory (or under the given roots)."""
        if not isinstance(value, str) or not value:
            raise self.fail(key, f"expected a {kind} (a non-empty string), got {value!r}")
        p = Path(value).expanduser()
        p = (p if p.is_absolute() else self.base / p).resolve()
        roots = write if isinstance(write, list) else list(dict.fromkeys([self.base.resolve(), PROJECT_ROOT,
                                                                           Path.cwd().resolve()]))
        if write and not any(p.is_relative_to(r) for r in roots):
            raise self.fail(key, f"{p} lies outside the allowed roots {', '.join(map(str, roots))} of what is "
                                 "written; write under one of them")
        if must_exist and not p.exists():
            raise self.fail(key, f"{p} does not exist; fix the path (relative paths start at {self.base})")
        return p

    def paths(self, key: str, value: Any, *, must_exist: bool = True) -> tuple[Path, ...]:
        items = [value] if isinstance(value, str) else value
        if not isinstance(items, list) or not items:
            raise self.fail(key, f"expected a path or a non-empty list of paths, got {value!r}")
        return tuple(self.path_of(f"{key}[{i}]", v, must_exist=must_exist) for i, v in enumerate(items))

    def strings(self, key: str, value: Any) -> tuple[str, ...]:
        if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
            raise self.fail(key, f"expected a list of non-empty strings, got {value!r}")
        return tuple(value)

    def unknown(self, key: str, table: dict, allowed: Iterable[str]) -> None:
        """Fail on the first key of ``table`` (whose keys are ``key`` + name) not in ``allowed``."""
        allowed = tuple(allowed)
        extra = sorted(set(table) - set(allowed))
        if extra:
            raise self.fail(f"{key}{extra[0]}", f"unknown key; allowed: {', '.join(sorted(allowed))}")

    def choice(self, key: str, value: Any, allowed: Sequence[str]) -> str:
        if value not in allowed:
            raise self.fail(key, f"expected one of {', '.join(allowed)}, got {value!r}")
        return value

    def value(self, key: str, value: Any, default: Any) -> Any:
        """``value`` checked against the type of the dataclass default it replaces."""
        if isinstance(default, bool) or default is None:  # None: the optional bools (current_correction)
            if isinstance(value, bool):
                return value
            if default is None and value == "auto":
                return None
            alt = ' or "auto"' if default is None else ""
            raise self.fail(key, f"expected true or false{alt}, got {value!r}")
        if isinstance(default, int) and not isinstance(default, float) and isinstance(value, int) \
                and not isinstance(value, bool):
            return value
        if isinstance(default, float) and isinstance(value, int | float) and not isinstance(value, bool):
            return float(value)
        if isinstance(default, str) and isinstance(value, str):
            return value
        if isinstance(default, tuple) and isinstance(value, list) and len(value) == len(default) \
                and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value):
            return tuple(float(v) for v in value)
        raise self.fail(key, f"expected {type(default).__name__}"
                             f"{f' of {len(default)} numbers' if isinstance(default, tuple) else ''}, got {value!r}")

    def fields(self, section: str, table: Any, cls: type, skip: tuple[str, ...] = ()) -> dict[str, Any]:
        """The keyword arguments of dataclass ``cls`` from table ``[section]``: every key one of its
        fields (but ``skip``), of the type of its default."""
        if not isinstance(table, dict):
            raise self.fail(section, f"expected a table [{section}], got {table!r}")
        defaults = {f.name: getattr(cls(), f.name) for f in dataclasses.fields(cls) if f.name not in skip}
        self.unknown(f"{section}.", table, defaults)
        return {k: self.value(f"{section}.{k}", v, defaults[k]) for k, v in table.items()}


def take(table: dict, key: str, kind: type | tuple, where: str, default: Any = ...) -> Any:
    """Pop ``key`` from ``table`` and check it is a ``kind`` (ints taken as floats where a
    float is expected, never bools as numbers); ``default`` when missing (else an error
    naming ``where``: the file and its table)."""
    if key not in table:
        if default is ...:
            raise ConfigError(f"{where}: missing key '{key}'")
        return default
    value = table.pop(key)
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if not isinstance(value, kind) or (kind in (int, float) and isinstance(value, bool)):
        raise ConfigError(f"{where}: '{key}' must be {getattr(kind, '__name__', kind)}, got {value!r}")
    return value


def no_extra(table: dict, where: str, see: str) -> None:
    """Fail when keys are left in ``table`` after :func:`take` (``see``: where the keys are listed)."""
    if table:
        raise ConfigError(f"{where}: unknown key(s) {sorted(table)}; see {see} for the allowed keys")


def ocean_spec(reader: ConfigReader, table: Any, default_name: str, kinds: Sequence[str],
               generated: Path | None = None) -> OceanSourceSpec:
    """An ``[ocean]`` table as an :class:`OceanSourceSpec`: ``location`` one of OceanLocation,
    ``kind`` one of ``kinds`` (the registered products), local paths relative to the file's folder
    (existing, unless ``generated``: the folder a simulation writes them into), a template's fixed
    folder too, generator options only for ``synthetic``."""
    if not isinstance(table, dict):
        raise reader.fail("ocean", f"expected a table [ocean], got {table!r}")
    reader.unknown("ocean.", table, (f.name for f in dataclasses.fields(OceanSourceSpec)))
    loc = reader.choice("ocean.location", table.get("location"), get_args(OceanLocation))
    kind = reader.choice("ocean.kind", table.get("kind", "roms"), kinds)
    kw: dict[str, Any] = {"name": table.get("name", default_name), "location": loc, "kind": kind}
    if not isinstance(kw["name"], str) or not kw["name"]:
        raise reader.fail("ocean.name", f"expected a non-empty string, got {kw['name']!r}")
    for k in ("template_step_h", "margin_deg"):
        if k in table:
            kw[k] = reader.value(f"ocean.{k}", table[k], getattr(OceanSourceSpec("x", "file"), k))
    if "synthetic" in table:
        if loc != "synthetic" or not isinstance(table["synthetic"], dict):
            raise reader.fail("ocean.synthetic", "expected a table of generator options, only with location = 'synthetic'")
        reader.unknown("ocean.synthetic.", table["synthetic"], SYNTHETIC_KEYS)
        kw["synthetic"] = dict(table["synthetic"])
    path = table.get("path", "")
    if loc in ("file", "directory", "glob"):
        if loc == "glob":
            if not isinstance(path, str) or not path:
                raise reader.fail("ocean.path", f"expected a glob pattern, got {path!r}")
            parent = reader.path_of("ocean.path", str(Path(path).parent) or ".", must_exist=generated is None)
            path = str(parent / Path(path).name)
            if generated is None and not list(parent.glob(Path(path).name)):
                raise reader.fail("ocean.path", f"no file matches {path}")
        else:
            path = str(reader.path_of("ocean.path", path, must_exist=generated is None))
    elif loc in ("opendap", "template", "copernicusmarine"):
        if not isinstance(path, str) or not path:
            raise reader.fail("ocean.path", f"expected a URL, template or dataset id for location '{loc}', got {path!r}")
        if loc == "template" and "://" not in path:  # local files: the fixed folder part obeys the roots
            head = Path(path.split("{", 1)[0])
            folder = head if path.split("{", 1)[0].endswith("/") else head.parent
            fixed = reader.path_of("ocean.path", str(folder), must_exist=False)
            path = str(fixed / os.path.relpath(path, folder))
    elif path:
        raise reader.fail("ocean.path", "a synthetic source has no path; put generator options in [ocean.synthetic]")
    kw["path"] = path
    try:
        return OceanSourceSpec(**kw)
    except ConfigError as exc:
        raise ConfigError(f"{reader.path}: {exc}") from None
