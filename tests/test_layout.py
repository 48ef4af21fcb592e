"""The layout the README describes, checked from the code's own imports.

- no import circle between modules of the shipped packages;
- harness.flight knows nothing of batches or the CLI, harness.batch nothing of the CLI;
- harness reaches reports only from its CLI (below it: the run directory, reports.rundir);
- reports never imports harness (the run directory, reports.rundir, sits below both);
- encounters reaches reports only for the one atomic writer (reports.rundir.files);
- nothing below the CLI imports the CLI;
- no module over MAX_LINES lines (the soft cap) but those OVER_CAP names, each with its reason;
- the planner stays liftable: the standard library, numpy and scipy only;
- the CLI is the only code that names a command-line flag.
"""

from __future__ import annotations

import ast
import functools
import re
from pathlib import Path

ROOT = Path(__file__).parents[1]
PACKAGES = ("planner", "encounters", "aircraft", "harness", "reports")
FLAG = re.compile(r"(?<![\w-])--[a-z][a-z-]+")


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


@functools.cache
def _sources() -> dict[str, Path]:
    return {_module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}


def _imports(path: Path, name: str) -> set[str]:
    """Every module an import in the file names (function-level imports too)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*up, base] if base else up)
            found.add(base)
            found |= {f"{base}.{a.name}" for a in node.names}
    return found


@functools.cache
def _graph() -> dict[str, set[str]]:
    sources = _sources()
    return {
        name: {m for m in _imports(path, name) if m in sources and m != name}
        for name, path in sources.items()
    }


def _circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def _edges(src: str, dst: str) -> list[str]:
    graph = _graph()
    return sorted(
        f"{a} -> {b}"
        for a, targets in graph.items()
        if a == src or a.startswith(src + ".")
        for b in targets
        if b == dst or b.startswith(dst + ".")
    )


def test_the_graph_sees_imports() -> None:
    # Guards the checks below against an import reader that finds nothing.
    graph = _graph()
    assert "harness.flight.loop" in graph["harness.batch.runner"]
    assert "planner.core" in graph["planner"]


def test_no_import_circle() -> None:
    assert _circles(_graph()) == []


def test_flight_knows_no_batch_and_no_cli() -> None:
    assert _edges("harness.flight", "harness.batch") == []
    assert _edges("harness.flight", "harness.cli") == []
    assert _edges("harness.batch", "harness.cli") == []


def test_harness_reaches_reports_only_from_its_cli() -> None:
    # Below the CLI the harness writes the run directory (reports.rundir), and reads nothing
    # else of the reports.
    offenders = [
        e
        for e in _edges("harness", "reports")
        if not e.startswith("harness.cli") and not e.split(" -> ")[1].startswith("reports.rundir")
    ]
    assert offenders == []


def test_reports_never_import_harness() -> None:
    assert _edges("reports", "harness") == []


def test_encounters_reach_reports_only_for_the_one_writer() -> None:
    offenders = [e for e in _edges("encounters", "reports")
                 if e.split(" -> ")[1] != "reports.rundir.files"]
    assert offenders == []
    assert "encounters.tomlfile -> reports.rundir.files" in _edges("encounters", "reports")


def test_nothing_below_the_cli_imports_it() -> None:
    offenders = [
        e
        for pkg in PACKAGES
        for e in _edges(pkg, "harness.cli")
        if not e.startswith("harness.cli")
    ]
    assert offenders == []


MAX_LINES = 600
# Modules above the cap, each with why it is not split yet.
OVER_CAP = {
    "harness.flight.guidance": "its modes are being typed (issue 24, item 2) in another change; "
    "split after that lands",
}


def test_no_module_is_over_the_soft_cap() -> None:
    sizes = {name: len(path.read_text().splitlines()) for name, path in _sources().items()}
    over = sorted(f"{name}: {n} lines" for name, n in sizes.items()
                  if n > MAX_LINES and name not in OVER_CAP)
    assert over == []
    still = sorted(name for name in OVER_CAP if sizes[name] > MAX_LINES)
    assert still == sorted(OVER_CAP)  # an exception that fits the cap now is struck off


def test_planner_imports_only_numpy_scipy_and_the_standard_library() -> None:
    import sys

    allowed = set(sys.stdlib_module_names) | {"numpy", "scipy", "planner"}
    foreign = sorted(
        f"{name}: {m}"
        for name, path in _sources().items()
        if name.split(".")[0] == "planner"
        for m in _imports(path, name)
        if m and m.split(".")[0] not in allowed
    )
    assert foreign == []


def _docstrings(tree: ast.Module) -> set[int]:
    kinds = (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)
    return {
        id(node.body[0].value)
        for node in ast.walk(tree)
        if isinstance(node, kinds)
        and node.body
        and isinstance(node.body[0], ast.Expr)
        and isinstance(node.body[0].value, ast.Constant)
    }


def _flags_named(name: str, path: Path) -> list[str]:
    """Flags in the file's string constants (docstrings may explain a flag; code may not)."""
    tree = ast.parse(path.read_text())
    docs = _docstrings(tree)
    return [
        f"{name}:{node.lineno}: {m}"
        for node in ast.walk(tree)
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docs
        for m in FLAG.findall(node.value)
    ]


def test_the_flag_reader_sees_flags() -> None:
    assert "harness.cli.batch" in " ".join(
        _flags_named("harness.cli.batch", _sources()["harness.cli.batch"])
    )


def test_only_the_cli_names_a_flag() -> None:
    named = [
        flag
        for name, path in _sources().items()
        if not name.startswith("harness.cli")
        for flag in _flags_named(name, path)
    ]
    assert named == []
