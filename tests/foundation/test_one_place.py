"""One place for each thing (issue 20), checked on the package's source: one TOML reader, the
paper's defaults defined once (pipeline.config), allowed values only in pipeline/types.py."""

from __future__ import annotations

import ast
import math
from pathlib import Path
from typing import get_args

import pipeline
from pipeline import types

PACKAGE = Path(pipeline.__file__).resolve().parent


def _modules() -> dict[str, ast.Module]:
    return {str(p.relative_to(PACKAGE.parent)): ast.parse(p.read_text(), str(p)) for p in sorted(PACKAGE.rglob("*.py"))}


def test_tomllib_only_in_the_config_reader():
    users = {name for name, tree in _modules().items() for node in ast.walk(tree)
             if (isinstance(node, ast.Import) and any(a.name == "tomllib" for a in node.names))
             or (isinstance(node, ast.ImportFrom) and node.module == "tomllib")}
    assert users == {"pipeline/config_reader.py"}


def _defaults(tree: ast.Module):
    """(name, value node) of every default: function arguments, class-level annotated fields,
    keyword arguments of calls (``default=`` named by the call's first string argument, e.g. an
    option's flag)."""
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            args = node.args
            positional = args.posonlyargs + args.args
            for arg, value in zip(positional[len(positional) - len(args.defaults):], args.defaults):
                yield arg.arg, value
            for arg, value in zip(args.kwonlyargs, args.kw_defaults):
                if value is not None:
                    yield arg.arg, value
        elif isinstance(node, ast.ClassDef):
            for stmt in node.body:
                if isinstance(stmt, ast.AnnAssign) and stmt.value is not None and isinstance(stmt.target, ast.Name):
                    yield stmt.target.id, stmt.value
        elif isinstance(node, ast.Call):
            flag = next((a.value for a in node.args if isinstance(a, ast.Constant) and isinstance(a.value, str)), "")
            for kw in node.keywords:
                if kw.arg is not None:
                    yield flag if kw.arg == "default" else kw.arg, kw.value


def _number(node: ast.AST) -> float | None:
    try:
        value = ast.literal_eval(node) if not isinstance(node, ast.BinOp) else eval(compile(ast.Expression(node), "", "eval"), {})
    except Exception:
        return None
    return float(value) if isinstance(value, int | float) and not isinstance(value, bool) else None


def test_paper_defaults_are_defined_once():
    found = []
    for name, tree in _modules().items():
        if name == "pipeline/config.py":
            continue
        for node in ast.walk(tree):  # the speed, wherever it is written as a number
            if isinstance(node, ast.BinOp | ast.Constant) and (value := _number(node)) is not None \
                    and math.isclose(value, 0.75 / 3.6, rel_tol=1e-3):
                found.append(f"{name}:{node.lineno}: {ast.unparse(node)}")
        for what, value in _defaults(tree):  # the pitch and depth, as defaults
            number = _number(value)
            key = what.lower().replace("-", "_")
            if (number == 26.0 and "pitch" in key) or (number == 60.0 and "depth" in key):
                found.append(f"{name}:{value.lineno}: {what} = {ast.unparse(value)}")
    assert not found, "paper defaults written again (use pipeline.config.PAPER_*):\n" + "\n".join(found)


def test_allowed_values_are_not_retyped():
    aliases = {n: frozenset(get_args(a)) for n, a in vars(types).items()
               if getattr(a, "__origin__", None) is not None and len(get_args(a)) > 1 and not n.isupper()}
    found = []
    for name, tree in _modules().items():
        if name == "pipeline/types.py":
            continue
        for node in ast.walk(tree):
            if isinstance(node, ast.Tuple | ast.List | ast.Set) and node.elts \
                    and all(isinstance(e, ast.Constant) and isinstance(e.value, str) for e in node.elts):
                values = frozenset(e.value for e in node.elts)
                hits = [n for n, allowed in aliases.items() if values == allowed]
                if hits:
                    found.append(f"{name}:{node.lineno}: {ast.unparse(node)} retypes {hits[0]}")
    assert not found, "allowed values retyped (use typing.get_args on pipeline.types):\n" + "\n".join(found)
