"""The main path is typed (issue 24): no `Any` in the annotations of the functions and classes
that carry an encounter from its model through a batch's executor and the loop to its rows.

Read from the source (the annotations are strings, many of their names imported only for
mypy): every annotation inside each named function or class (arguments, returns, fields,
annotated locals, nested functions) is walked for `Any`, for `Callable[..., X]` (whatever
arguments), and for a type alias built on `Any` anywhere in the shipped packages, except the
few that name parsed JSON or TOML (ALLOWED). The statuses and guidance modes are `Literal`
types, defined once.
"""

from __future__ import annotations

import ast
import functools
from pathlib import Path
from typing import get_args

import pytest

ROOT = Path(__file__).parents[1]
PACKAGES = ("planner", "encounters", "aircraft", "harness", "reports")

# module -> the functions and classes of the main path in it
MAIN_PATH: dict[str, tuple[str, ...]] = {
    "encounters.random_model": (
        "EncounterModel",
        "RandomEncounterModel",
        "model_from_name",
        "model_from_toml",
        "sample",
        "sample_seed_sequence",
    ),
    "encounters.mitll.model": ("MitllEncounterModel",),
    "harness.flight.loop": ("mission_time_limit_s", "_clock", "run_encounter", "_Run", "_result"),
    "harness.flight.results": ("EncounterResult",),
    "harness.flight.config": ("LoopConfig",),
    "harness.flight.guidance": ("PathManager",),
    "harness.batch.runner": (
        "BatchSpec",
        "flown_equipages",
        "encounter_seeds",
        "sample_encounter",
        "encounter_id_of",
        "ChunkResult",
        "_failure_row",
        "fly_encounter",
        "fly_chunk",
        "StoredChunk",
        "FlyAndStore",
        "lost_chunk",
        "run_batch",
    ),
    "harness.batch.executors": (
        "MapChunks",
        "Executor",
        "LocalPool",
        "DaskExecutor",
        "make_executor",
    ),
    "harness.batch.security": ("cluster_security",),
    "harness.batch.sweep": ("SweepPoint", "SweepPlan", "fly_point"),
    "harness.cli.common": (
        "add_config_flag",
        "add_aircraft_flag",
        "aircraft_argument",
        "flown_aircraft",
        "loop_config",
    ),
    "harness.cli.batch": (
        "build_spec",
        "check_equipages",
        "rerun_templates",
        "manifest",
        "flown_volumes",
        "loop_record",
        "_in_batch",
        "finish",
        "main",
        "scheduler_security",
        "_fly",
        "summary_line",
    ),
    "harness.cli.sweep": ("grid_of", "build_plan", "main", "_open_store", "_fly"),
    "harness.cli.run": ("main", "_fly", "run_manifest"),
    "harness.cli.check_equipage": ("check",),
}
# Aliases built on Any that honestly name parsed JSON or TOML (json.loads, tomllib).
ALLOWED = {"JsonObject", "TomlValue"}


def _path(module: str) -> Path:
    base = ROOT.joinpath(*module.split("."))
    return base / "__init__.py" if base.is_dir() else base.with_suffix(".py")


@functools.cache
def _tree(module: str) -> ast.Module:
    return ast.parse(_path(module).read_text())


def _mentions_any(node: ast.AST) -> bool:
    """Whether an annotation or an alias's value says Any or Callable[..., X]."""
    if isinstance(node, ast.Constant) and isinstance(node.value, str):  # a quoted annotation
        return _mentions_any(ast.parse(node.value, mode="eval").body)
    for sub in ast.walk(node):
        if isinstance(sub, ast.Name) and sub.id == "Any":
            return True
        if isinstance(sub, ast.Attribute) and sub.attr == "Any":
            return True
        if (
            isinstance(sub, ast.Subscript)
            and _name(sub.value) == "Callable"
            and isinstance(sub.slice, ast.Tuple)
            and sub.slice.elts
            and isinstance(sub.slice.elts[0], ast.Constant)
            and sub.slice.elts[0].value is Ellipsis
        ):
            return True
    return False


def _name(node: ast.AST) -> str | None:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        return node.attr
    return None


@functools.cache
def _any_aliases() -> frozenset[str]:
    """Module-level `X = <type built on Any>` (or `X: TypeAlias = ...`) in the packages."""
    found: set[str] = set()
    for pkg in PACKAGES:
        for path in (ROOT / pkg).rglob("*.py"):
            for node in ast.parse(path.read_text()).body:
                if isinstance(node, ast.Assign) and len(node.targets) == 1:
                    target, value = node.targets[0], node.value
                elif isinstance(node, ast.AnnAssign) and node.value is not None:
                    target, value = node.target, node.value
                else:
                    continue
                if isinstance(target, ast.Name) and _is_type(value) and _mentions_any(value):
                    found.add(target.id)
    return frozenset(found)


def _is_type(value: ast.expr) -> bool:
    """A value that is a type expression (a subscript, a union, a name), not data."""
    if isinstance(value, ast.Name):
        return value.id == "Any"
    if isinstance(value, ast.BinOp):
        return _is_type(value.left) or _is_type(value.right)
    return isinstance(value, ast.Subscript)


def _annotations(node: ast.AST) -> list[tuple[int, ast.expr]]:
    """(line, annotation) of everything annotated inside a function or class."""
    out: list[tuple[int, ast.expr]] = []
    for sub in ast.walk(node):
        if isinstance(sub, ast.arg) and sub.annotation is not None:
            out.append((sub.lineno, sub.annotation))
        elif isinstance(sub, (ast.FunctionDef, ast.AsyncFunctionDef)) and sub.returns is not None:
            out.append((sub.lineno, sub.returns))
        elif isinstance(sub, ast.AnnAssign):
            out.append((sub.lineno, sub.annotation))
    return out


def _untyped(node: ast.AST, aliases: frozenset[str] | None = None) -> list[str]:
    """Where an annotation inside node says Any (directly or through an alias)."""
    if aliases is None:
        aliases = _any_aliases() - ALLOWED
    bad = []
    for line, annotation in _annotations(node):
        named = {n.id for n in ast.walk(annotation) if isinstance(n, ast.Name)}
        if isinstance(annotation, ast.Constant) and isinstance(annotation.value, str):
            quoted = ast.parse(annotation.value, mode="eval").body
            named |= {n.id for n in ast.walk(quoted) if isinstance(n, ast.Name)}
        if _mentions_any(annotation) or named & aliases:
            bad.append(f"{line}: {ast.unparse(annotation)}")
    return bad


def _definition(module: str, name: str) -> ast.AST:
    for node in _tree(module).body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)) and node.name == name:
            return node
    raise AssertionError(f"{module} defines no {name} (the main path moved: update MAIN_PATH)")


CASES = [(m, n) for m, names in MAIN_PATH.items() for n in names]


@pytest.mark.parametrize(("module", "name"), CASES, ids=[f"{m}.{n}" for m, n in CASES])
def test_no_any_on_the_main_path(module: str, name: str) -> None:
    node = _definition(module, name)
    assert _annotations(node), f"{module}.{name} has no annotations to check"
    assert _untyped(node) == [], f"{module}.{name}: Any in its annotations"


def test_the_reader_sees_any() -> None:
    # Guards the check above against a reader that finds nothing: what it must refuse.
    source = """
Loose = dict[str, Any]
Calls = Callable[..., int]
def f(a: Any, b: "list[Any]", c: typing.Any, d: Loose, e: Calls, g: JsonObject) -> int:
    x: dict[str, Any] = {}
    def inner(y: Loose) -> None: ...
    return 0
"""
    tree = ast.parse(source)
    aliases = {
        n.targets[0].id
        for n in tree.body
        if isinstance(n, ast.Assign) and _is_type(n.value) and _mentions_any(n.value)
    }
    assert aliases == {"Loose", "Calls"}
    flagged = sorted(line.split(": ", 1)[1] for line in _untyped(tree.body[2], frozenset(aliases)))
    assert flagged == sorted(
        ["Any", "'list[Any]'", "typing.Any", "Loose", "Calls", "dict[str, Any]", "Loose"]
    )  # JsonObject: not an alias here
    assert "Ref" in _any_aliases()  # harness.equipages: str | Callable[..., Any]
    assert {"JsonObject", "TomlValue"} <= _any_aliases()  # the allowed ones are aliases too


def test_statuses_are_one_literal() -> None:
    from harness.cli.run import FAILED
    from harness.flight.results import STATUSES, Status

    assert STATUSES == get_args(Status) == ("ok", "diverged", "planner_error", "timeout", "error")
    assert set(FAILED) <= set(STATUSES)
    # Defined once: no other module of the packages spells the list again.
    spelled = [
        str(path.relative_to(ROOT))
        for pkg in PACKAGES
        for path in (ROOT / pkg).rglob("*.py")
        for node in ast.walk(ast.parse(path.read_text()))
        if isinstance(node, (ast.Tuple, ast.List, ast.Set))
        and {"diverged", "timeout"} <= {e.value for e in node.elts if isinstance(e, ast.Constant)}
    ]
    assert spelled == ["harness/flight/results.py"]  # Status


def test_guidance_modes_are_one_literal() -> None:
    from harness.flight.guidance import DONE, LINE, MODES, ORBIT, Mode

    assert MODES == get_args(Mode) == (LINE, ORBIT, DONE) == ("line", "orbit", "done")


def test_both_models_are_encounter_models() -> None:
    from encounters import EncounterModel, RandomEncounterModel
    from encounters.mitll.model import MitllEncounterModel

    for model in (RandomEncounterModel(), MitllEncounterModel()):
        assert isinstance(model, EncounterModel)
