"""The code a stage depends on, derived from its function's imports (no hand-kept table).

A stage's code version is the SHA-256 over the source files of the modules its run function
reaches through imports: the imports written in the function's body (the deferred imports of
an adapter) and at the top of the module that defines it, then, transitively, every import of
every reached module of the project (``pipeline`` and the defining module's own file), and the
``__init__.py`` of each package on the way; not the driver's package (:data:`ORCHESTRATION`).
The distributions whose versions shape the outputs are the third-party top-level packages
reached, mapped to their distributions (:func:`distribution_of`), plus what the stage declares
(a tool it runs as a program, for example).
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import importlib.util
import inspect
import re
import sys
from collections.abc import Callable, Iterable
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
#: the driver's own package: it runs the stages but shapes none of their outputs, so its modules
#: are not followed (the module declaring a stage's function is included as that function's home)
ORCHESTRATION = "pipeline.run"


#: ``from X import a, b`` (names in parentheses may span lines) and ``import X, Y as Z``; indented
#: ones too (deferred imports) unless only the module's top level is asked for
_FROM = r"from[ \t]+(\.*[\w.]*)[ \t]+import[ \t]+(\([^)]*\)|[^\n#;]*)"
_PLAIN = r"import[ \t]+([^\n#;]*)"
_ANY = re.compile(rf"^[ \t]*(?:{_FROM}|{_PLAIN})", re.MULTILINE)
_TOP = re.compile(rf"^(?:{_FROM}|{_PLAIN})", re.MULTILINE)


def _imports(text: str, package: str, *, top_level: bool = False) -> set[str]:
    """Absolute names of the modules ``text`` imports (``from a import b``: ``a`` and ``a.b``).

    Read with regular expressions rather than parsed (parsing every module took longer than
    a no-op run's hashing): an import written inside a string is over-counted, never missed."""
    out: set[str] = set()
    for m in (_TOP if top_level else _ANY).finditer(text):
        base, names, plain = m.groups()
        if plain is not None:
            out |= {n.split()[0] for n in plain.split(",") if n.strip()}
            continue
        level = len(base) - len(base.lstrip("."))
        base = base.lstrip(".")
        if level:
            parts = package.split(".")
            base = ".".join(parts[: len(parts) - level + 1] + ([base] if base else []))
        out.add(base)
        out |= {f"{base}.{n.split()[0]}" for n in names.strip("()").split(",") if n.strip() and n.split()[0] != "*"}
    return {m for m in out if m and all(p.isidentifier() for p in m.split("."))}


@functools.cache
def _file(module: str) -> Path | None:
    """Source file of a ``pipeline`` module, found without importing it (None: not a module)."""
    parts = module.split(".")
    if parts[0] != "pipeline":
        return None
    base = PACKAGE.joinpath(*parts[1:])
    for path in ([base.with_suffix(".py")] if len(parts) > 1 else []) + [base / "__init__.py"]:
        if path.is_file():
            return path
    return None


@functools.cache
def _source(path: Path) -> bytes:
    """A source file's bytes, read once per run (:func:`clear`)."""
    return path.read_bytes()


@functools.cache
def _file_imports(path: Path, package: str) -> frozenset[str]:
    return frozenset(_imports(_source(path).decode(), package))


def _package_of(module: str, path: Path) -> str:
    return module if path.name == "__init__.py" else module.rpartition(".")[0]


def _home(module: str) -> Path | None:
    """The source file of a root's module: a ``pipeline`` module, one already imported (the module
    defining a stage's function), or one found on the path (an export writer named by string)."""
    path = _file(module) or getattr(sys.modules.get(module), "__file__", None)
    if path is None and not module.startswith("pipeline."):
        try:
            spec = importlib.util.find_spec(module)
        except (ImportError, ValueError):
            spec = None
        path = spec.origin if spec else None
    return Path(path).resolve() if path and str(path).endswith(".py") else None


@functools.cache
def _closure(roots: tuple[Callable | str, ...]) -> tuple[frozenset[Path], frozenset[str]]:
    """The source files the roots reach and the third-party top-level names they import. A root
    is a function (its body's imports and its module's top-level imports are followed, its
    module's file is included) or a module name (the module and everything it imports)."""
    files: set[Path] = set()
    todo: list[str] = []
    local: set[str] = set()  # the top-level packages of roots outside pipeline (tests/): not tools
    for root in roots:
        module = root if isinstance(root, str) else root.__module__
        local.add(module.split(".")[0])
        home = _home(module)
        if home is None:
            continue
        files.add(home)
        package = _package_of(module, home)
        if isinstance(root, str):
            todo += sorted(_file_imports(home, package))
        else:
            todo += sorted(_imports(_source(home).decode(), package, top_level=True))
            todo += sorted(_imports(inspect.getsource(root), package))
    seen: set[str] = set()
    third: set[str] = set()
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        parts = name.split(".")
        if parts[0] != "pipeline":
            if parts[0] not in sys.stdlib_module_names and parts[0] not in local:
                third.add(parts[0])
            continue
        if name == ORCHESTRATION or name.startswith(ORCHESTRATION + "."):
            continue
        todo += [".".join(parts[:i]) for i in range(1, len(parts))]  # importing a.b runs a/__init__.py
        path = _file(name)
        if path is None or path in files:
            continue
        files.add(path)
        todo += sorted(_file_imports(path, _package_of(name, path)))
    return frozenset(files), frozenset(third)


@functools.cache
def distribution_of(top: str) -> tuple[str, str] | None:
    """The installed distribution that provides the top-level package ``top`` and its version
    (None: none, e.g. not installed). The distribution of the same name first (numpy); else the
    ``*.dist-info`` folders beside the package whose ``top_level.txt`` or ``RECORD`` lists it
    (rerun -> rerun-sdk, PIL -> pillow), those whose name contains ``top`` read first. The same
    answer as :func:`importlib.metadata.packages_distributions`, which reads every
    distribution's RECORD (0.4 s, most of a no-op run's planning)."""
    try:
        return _name_version(importlib.metadata.distribution(top))
    except importlib.metadata.PackageNotFoundError:
        pass
    try:
        spec = importlib.util.find_spec(top)
    except (ImportError, ValueError):
        return None
    if spec is None:
        return None
    locations = list(spec.submodule_search_locations or []) or ([spec.origin] if spec.origin else [])
    for site in sorted({Path(loc).parent for loc in locations}):
        infos = sorted(site.glob("*.dist-info"), key=lambda d: top.lower() not in d.name.lower())
        for info in infos:
            listed = (info / "top_level.txt").read_text().split() if (info / "top_level.txt").is_file() else []
            record = (info / "RECORD").read_text() if not listed and (info / "RECORD").is_file() else ""
            if top in listed or re.search(rf"^{re.escape(top)}(/|\.py,|\.[^/,]*\.so,)", record, re.MULTILINE):
                return _name_version(importlib.metadata.Distribution.at(info))
    return None


def _name_version(dist: importlib.metadata.Distribution) -> tuple[str, str]:
    meta = dist.metadata  # parsed once for both
    return meta["Name"], meta["Version"]


def _rel(path: Path) -> str:
    return str(path.relative_to(PACKAGE)) if path.is_relative_to(PACKAGE) else path.name


def code_files(roots: Iterable[Callable | str]) -> list[Path]:
    """Every source file the roots (functions, module names) reach (sorted)."""
    return sorted(_closure(tuple(roots))[0])


def code_digest(roots: Iterable[Callable | str]) -> str:
    """SHA-256 over the relative paths and contents of :func:`code_files`."""
    h = hashlib.sha256()
    for f in code_files(roots):
        h.update(_rel(f).encode() + b"\0" + _source(f) + b"\0")
    return h.hexdigest()


def tools(roots: Iterable[Callable | str], declared: Iterable[str] = ()) -> dict[str, str]:
    """Distribution -> installed version of the third-party packages the roots import, and of
    ``declared`` (``"absent"`` when not installed), sorted by name."""
    found = dict(d for top in _closure(tuple(roots))[1] if (d := distribution_of(top)))
    found |= {d: installed_version(d) for d in declared if d not in found}
    return {d: found[d] for d in sorted(found, key=str.lower)}


@functools.cache
def installed_version(dist: str) -> str:
    """The installed version of a distribution (``"absent"`` when it is not installed)."""
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return "absent"


def clear() -> None:
    """Forget the parsed sources (they may have changed since this process last read them)."""
    _file.cache_clear()
    _source.cache_clear()
    _closure.cache_clear()
    _file_imports.cache_clear()
