"""No on-disk path of the output tree is spelled outside ``pipeline/layout.py``: the package's
source is scanned for string literals that build paths (an operand of ``/``, or the argument of
``Path()``, ``glob``, ``open``, ``atomic_path``, ...). What is found elsewhere must be on the
explicit allow-list below, each entry with why it is not a path of a deployment's output tree."""

from __future__ import annotations

import ast

from pipeline.codegraph import PACKAGE

#: literals that are not output-tree paths, and why
ALLOWED: dict[str, str] = {
    "*/": "a glob of sub-folders (cli: the deployment folders under an output root)",
    "*.nc": "an ocean product given as a directory or a glob (an input, not an output)",
    "{}-{}.nc": "a sealed subset in the ocean cache (ocean_cache_dir: shared by deployments, outside DIR/<dep>)",
    ".*.tmp": "pipeline.io's own temporary files beside a final path",
    "rerun": "the rerun executable beside the interpreter",
    "*{}": "the files of a registered export format's suffix (the suffix comes from the format registry)",
    "__init__.py": "source files (pipeline.codegraph)",
    ".py": "source files (pipeline.codegraph)",
    "*.dist-info": "installed distributions' metadata (pipeline.codegraph: a stage's tools)",
    "top_level.txt": "installed distributions' metadata (pipeline.codegraph: a stage's tools)",
    "RECORD": "installed distributions' metadata (pipeline.codegraph: a stage's tools)",
    "gshhs_{}.dat": "the coastline data files (inputs)",
    "gshhsmeta_{}.dat": "the coastline data files (inputs)",
    "data": "the lower-case links to Slocum binaries in a sensor-cache folder (ingest's input side)",
    "{}.{}": "a compliance checker report beside the checked file",
    "{}.json": "a compliance checker report beside the checked file",
    "catalog": "the input catalog (catalog/deployments/ of the working directory)",
    "deployments": "the input catalog (catalog/deployments/ of the working directory)",
}
#: modules whose trees are not a deployment's outputs
ALLOWED_MODULES: dict[str, str] = {
    "layout.py": "the one place that names the output tree",
    "run/catalog.py": "descriptors, the output root and the generated-archive root (DIR/_generated), not DIR/<dep>",
    "sim": "the simulator's generated archive, ocean, truth and twin trees (under DIR/_generated or its own out)",
}
PATH_CALLS = {"glob", "rglob", "Path", "with_suffix", "with_name", "joinpath", "open", "atomic_path"}


def _literal(node: ast.AST) -> str | None:
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return node.value
    if isinstance(node, ast.JoinedStr):
        return "".join(v.value if isinstance(v, ast.Constant) else "{}" for v in node.values)
    return None


def path_literals(source: str) -> list[tuple[int, str]]:
    """(line, literal) of every string that builds a path in ``source`` (f-string fields as {})."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Div):
            operands = [node.left, node.right]
        elif isinstance(node, ast.Call) and (getattr(node.func, "attr", None) or getattr(node.func, "id", "")) in PATH_CALLS:
            operands = list(node.args)
        else:
            continue
        found += [(node.lineno, s) for s in map(_literal, operands) if s is not None and s not in ("r", "rb", "w", "wb")]
    return found


def test_the_scan_finds_what_it_should():
    found = [s for _, s in path_literals('p = root / "replay" / f"{m}.parquet"\nq = Path("reports/index.html")\n'
                                         'for f in d.glob("*.rrd"): pass\n')]
    assert sorted(found) == sorted(["replay", "{}.parquet", "reports/index.html", "*.rrd"])


def test_no_output_tree_path_outside_the_layout():
    bad = []
    for src in sorted(PACKAGE.rglob("*.py")):
        rel = src.relative_to(PACKAGE).as_posix()
        if any(rel == m or rel.startswith(m + "/") for m in ALLOWED_MODULES):
            continue
        bad += [f"{rel}:{line}: {text!r}" for line, text in path_literals(src.read_text()) if text not in ALLOWED]
    assert not bad, "path literals outside pipeline/layout.py (move them into DeploymentLayout):\n" + "\n".join(bad)
