"""The layout the README describes, checked from the code's own imports.

- no import circle between modules of the shipped packages;
- harness.flight knows nothing of batches or the CLI, harness.batch nothing of the CLI;
- harness reaches reports only from its CLI (below it: the run directory, reports.rundir);
- reports never imports harness (the run directory, reports.rundir, sits below both);
- encounters reaches reports only for the one atomic writer (reports.rundir.files);
- nothing below the CLI imports the CLI;
- no module over MAX_LINES lines (the soft cap) but those OVER_CAP names, each with its reason;
- the planner stays liftable: the standard library, numpy and scipy only;
- the CLI is the only code that names a command-line flag;
- every test that flies JSBSim, starts the CLI in a process of its own or starts a server (moto's
  S3, Dask) is marked slow, so that `pytest -m "not slow"` stays the quick loop.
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
    offenders = [
        e for e in _edges("encounters", "reports") if e.split(" -> ")[1] != "reports.rundir.files"
    ]
    assert offenders == []
    assert "encounters.tomlfile -> reports.rundir.files" in _edges("encounters", "reports")


def test_nothing_below_the_cli_imports_it() -> None:
    offenders = [
        e for pkg in PACKAGES for e in _edges(pkg, "harness.cli") if not e.startswith("harness.cli")
    ]
    assert offenders == []


MAX_LINES = 600
# Modules above the cap, each with why it is not split yet.
OVER_CAP: dict[str, str] = {}


def test_no_module_is_over_the_soft_cap() -> None:
    sizes = {name: len(path.read_text().splitlines()) for name, path in _sources().items()}
    over = sorted(
        f"{name}: {n} lines" for name, n in sizes.items() if n > MAX_LINES and name not in OVER_CAP
    )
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


# -- the test tiers -----------------------------------------------------------------------------
# Read from the tests' own code: a test is heavy if it, a function it calls or a fixture it takes
# (in its module, an imported tests module or a conftest.py above it) does one of these.

TESTS = ROOT / "tests"
HEAVY_PACKAGES = {
    "jsbsim": "imports jsbsim",
    "moto": "imports moto",
    "distributed": "imports Dask",
    "dask": "imports Dask",
}
FLIGHT_CALLS = {"run_encounter", "Ownship", "bare_model"}  # each flies JSBSim
SERVER_CALLS = {"DaskExecutor"}
EXECUTOR_SERVERS = {"scheduler", "local_cluster"}  # make_executor's keywords that start Dask
PROCESS_TARGETS = {"harness.cli": "starts the CLI", "moto.server": "starts moto's server"}
SUBPROCESS = {"run", "Popen", "check_call", "check_output", "call"}
FLYING_COMMANDS = {"run", "batch", "sweep", "repair"}  # `main([...]) == 0` of one flies JSBSim


def _first_word(
    node: ast.expr, scope: dict[str, ast.FunctionDef], lists: dict[str, ast.expr], depth: int = 0
) -> str | None:
    """The command an argv expression starts with: a list, a name bound to one, a call of a
    function returning one, or a list starting with one of those unpacked."""
    if depth > 5:
        return None
    if isinstance(node, ast.List) and node.elts:
        head = node.elts[0]
        if isinstance(head, ast.Constant) and isinstance(head.value, str):
            return head.value
        if isinstance(head, ast.Starred):
            return _first_word(head.value, scope, lists, depth + 1)
    if isinstance(node, ast.Name) and node.id in lists:
        return _first_word(lists[node.id], scope, lists, depth + 1)
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in scope:
        for ret in ast.walk(scope[node.func.id]):
            if isinstance(ret, ast.Return) and ret.value is not None:
                return _first_word(ret.value, scope, lists, depth + 1)
    return None


def _is_slow_mark(node: ast.expr, aliases: set[str]) -> bool:
    """`pytest.mark.slow`, a name bound to it, or a list of marks holding it."""
    if isinstance(node, (ast.List, ast.Tuple)):
        return any(_is_slow_mark(e, aliases) for e in node.elts)
    if isinstance(node, ast.Call):
        node = node.func
    if isinstance(node, ast.Name):
        return node.id in aliases
    return (
        isinstance(node, ast.Attribute)
        and node.attr == "slow"
        and isinstance(node.value, ast.Attribute)
        and node.value.attr == "mark"
    )


def _is_fixture(fn: ast.FunctionDef) -> str | None:
    """The fixture's name if fn is one."""
    for dec in fn.decorator_list:
        call = dec if isinstance(dec, ast.Call) else None
        target = call.func if call else dec
        if isinstance(target, ast.Attribute) and target.attr == "fixture":
            for kw in call.keywords if call else []:
                if kw.arg == "name" and isinstance(kw.value, ast.Constant):
                    return str(kw.value.value)
            return fn.name
    return None


class _TestModule:
    """One file under tests/: its functions, fixtures, imported names and slow marks."""

    def __init__(self, name: str, source: str) -> None:
        self.name = name
        self.tree = ast.parse(source)
        self.functions: dict[str, ast.FunctionDef] = {}
        self.fixtures: dict[str, str] = {}  # fixture name -> function name
        self.imported: dict[str, tuple[str, str]] = {}  # bound name -> (module, attribute)
        self.tests: dict[str, tuple[ast.FunctionDef, bool]] = {}  # id -> (test, marked slow)
        package = name.rpartition(".")[0]
        aliases: set[str] = set()
        module_slow = False
        for node in self.tree.body:
            if isinstance(node, ast.Import):
                for a in node.names:
                    self.imported[a.asname or a.name.split(".")[0]] = (a.name, "")
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    up = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join([*up, base] if base else up)
                for a in node.names:
                    self.imported[a.asname or a.name] = (base, a.name)
            elif (
                isinstance(node, ast.Assign)
                and len(node.targets) == 1
                and isinstance(node.targets[0], ast.Name)
            ):
                if node.targets[0].id == "pytestmark":
                    module_slow = _is_slow_mark(node.value, aliases)
                elif _is_slow_mark(node.value, set()):
                    aliases.add(node.targets[0].id)
        # a heavy package imported at the top makes every test of the module heavy
        self.module_reasons = [
            f"{HEAVY_PACKAGES[m.split('.')[0]]} (its module)"
            for m, _ in self.imported.values()
            if m.split(".")[0] in HEAVY_PACKAGES
        ][:1]
        for node in self.tree.body:
            if isinstance(node, ast.FunctionDef):
                self.functions[node.name] = node
                fixture = _is_fixture(node)
                if fixture:
                    self.fixtures[fixture] = node.name
                elif node.name.startswith("test"):
                    slow = module_slow or any(
                        _is_slow_mark(d, aliases) for d in node.decorator_list
                    )
                    self.tests[node.name] = (node, slow)
            elif isinstance(node, ast.ClassDef) and node.name.startswith("Test"):
                cls_slow = module_slow or any(
                    _is_slow_mark(d, aliases) for d in node.decorator_list
                )
                for fn in node.body:
                    if isinstance(fn, ast.FunctionDef) and fn.name.startswith("test"):
                        slow = cls_slow or any(_is_slow_mark(d, aliases) for d in fn.decorator_list)
                        self.tests[f"{node.name}::{fn.name}"] = (fn, slow)


def _direct_reasons(module: _TestModule, fn: ast.FunctionDef) -> list[str]:
    """What fn itself does that makes a test heavy."""
    heavy_names = {
        bound: HEAVY_PACKAGES[mod.split(".")[0]]
        for bound, (mod, _) in module.imported.items()
        if mod.split(".")[0] in HEAVY_PACKAGES
    }
    reasons: list[str] = []
    strings: set[str] = set()
    spawns = False
    scope = {
        **module.functions,
        **{f.name: f for f in ast.walk(fn) if isinstance(f, ast.FunctionDef) and f is not fn},
    }
    lists = {
        a.targets[0].id: a.value
        for a in ast.walk(fn)
        if isinstance(a, ast.Assign) and len(a.targets) == 1 and isinstance(a.targets[0], ast.Name)
    }
    cli_main = {
        bound for bound, origin in module.imported.items() if origin == ("harness.cli.main", "main")
    }
    for node in ast.walk(fn):
        if (
            isinstance(node, ast.Compare)
            and isinstance(node.left, ast.Call)
            and isinstance(node.left.func, ast.Name)
            and node.left.func.id in cli_main
            and node.left.args
            and [type(o) for o in node.ops] == [ast.Eq]
            and isinstance(node.comparators[0], ast.Constant)
            and node.comparators[0].value == 0
        ):
            word = _first_word(node.left.args[0], scope, lists)
            if word in FLYING_COMMANDS:
                reasons.append(f"flies JSBSim (wellclear {word}, in process)")
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            names = (
                [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else [node.module or ""]
            )
            reasons += [
                HEAVY_PACKAGES[n.split(".")[0]] for n in names if n.split(".")[0] in HEAVY_PACKAGES
            ]
        elif isinstance(node, ast.Name) and node.id in heavy_names:
            reasons.append(heavy_names[node.id])
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            strings.add(node.value)
        elif isinstance(node, ast.Call):
            f = node.func
            called = (
                f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else ""
            )
            if called in FLIGHT_CALLS:
                reasons.append(f"flies JSBSim ({called})")
            elif (
                called in SERVER_CALLS
                or called == "make_executor"
                and any(kw.arg in EXECUTOR_SERVERS for kw in node.keywords)
            ):
                reasons.append(f"starts Dask ({called})")
            origin = (
                module.imported.get(f.id, ("", ""))[0]
                if isinstance(f, ast.Name)
                else module.imported.get(f.value.id, ("", ""))[0]
                if isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name)
                else ""
            )
            spawns |= origin == "subprocess" and called in SUBPROCESS
    if spawns:
        reasons += [why for target, why in PROCESS_TARGETS.items() if target in strings]
    return reasons


class _TestSuite:
    """Every module under tests/, and which of their tests are heavy, and why."""

    def __init__(self, sources: dict[str, str]) -> None:
        self.modules = {name: _TestModule(name, text) for name, text in sources.items()}
        self._memo: dict[tuple[str, str], list[tuple[str, tuple[str, ...]]]] = {}

    def _fixture(self, module: str, name: str) -> tuple[str, str] | None:
        """Where pytest finds fixture `name` for a test in module: the module (defined or
        imported there), then each conftest.py up to tests/."""
        mod = self.modules[module]
        if name in mod.fixtures:
            return module, mod.fixtures[name]
        if name in mod.imported:
            src, attr = mod.imported[name]
            if src in self.modules and attr in self.modules[src].fixtures:
                return src, self.modules[src].fixtures[attr]
        package = module.rpartition(".")[0]
        while package:
            conftest = self.modules.get(f"{package}.conftest")
            if conftest and name in conftest.fixtures:
                return conftest.name, conftest.fixtures[name]
            package = package.rpartition(".")[0]
        return None

    def reasons(
        self, module: str, function: str, fn: ast.FunctionDef | None = None
    ) -> list[tuple[str, tuple[str, ...]]]:
        """Why the function is heavy, each with the functions and fixtures that lead to what
        does it; [] if it is not."""
        key = (module, function)
        if key in self._memo:
            return self._memo[key]
        self._memo[key] = []  # a cycle adds nothing
        mod = self.modules[module]
        fn = fn or mod.functions[function]
        is_test = function in mod.tests
        # a test's or fixture's parameters are fixtures, a helper's are arguments
        takes_fixtures = is_test or function in mod.fixtures.values()
        found = [
            (why, ())
            for why in [*(mod.module_reasons if is_test else []), *_direct_reasons(mod, fn)]
        ]
        uses: list[tuple[str, str]] = []
        for node in ast.walk(fn):
            if isinstance(node, ast.Name) and node.id != function:
                if node.id in mod.functions:
                    uses.append((module, node.id))
                elif node.id in mod.imported:
                    src, attr = mod.imported[node.id]
                    if src in self.modules and attr in self.modules[src].functions:
                        uses.append((src, attr))
        for arg in [*fn.args.posonlyargs, *fn.args.args, *fn.args.kwonlyargs]:
            where = self._fixture(module, arg.arg) if takes_fixtures else None
            if where:
                uses.append(where)
        for dec in fn.decorator_list:  # @pytest.mark.usefixtures("name")
            if isinstance(dec, ast.Call) and getattr(dec.func, "attr", "") == "usefixtures":
                for a in dec.args:
                    where = self._fixture(module, str(getattr(a, "value", "")))
                    if where:
                        uses.append(where)
        for src, name in uses:
            found += [(why, (name, *path)) for why, path in self.reasons(src, name)[:1]]
        self._memo[key] = found
        return found

    def heavy_tests(self) -> dict[str, tuple[str, bool]]:
        """test id -> (the first reason it is heavy, marked slow), for every heavy test."""
        out = {}
        for name, mod in self.modules.items():
            for test, (fn, slow) in mod.tests.items():
                found = self.reasons(name, test, fn)
                if found:
                    why, path = found[0]
                    via = f" (via {' -> '.join(path)})" if path else ""
                    out[f"{name.replace('.', '/')}.py::{test}"] = (why + via, slow)
        return out


@functools.cache
def _suite() -> _TestSuite:
    return _TestSuite(
        {
            _module_name(p): p.read_text()
            for p in sorted(TESTS.rglob("*.py"))
            if "data" not in p.relative_to(TESTS).parts
        }
    )


def test_the_tier_check_sees_heavy_tests() -> None:
    # Guards the check below against a reader that finds nothing: one test of each kind.
    heavy = _suite().heavy_tests()
    assert (
        heavy[
            "tests/harness/test_damaged_parts.py::test_a_run_directory_written_before_"
            "checksums_still_reads"
        ][0]
        == "starts the CLI (via intact -> wellclear)"
    )
    assert (
        heavy["tests/reports/test_build.py::test_build_report_writes_every_output"][0]
        == "starts the CLI (via run_copy -> batch_dir -> run_batch)"
    )
    assert (
        heavy["tests/aircraft/test_book_figures.py::test_the_stall_speed_is_the_book_s"][0]
        == "imports jsbsim (its module)"
    )
    tls = _suite().reasons(
        "tests.harness.test_tls_cluster",
        "test_a_batch_through_the_tls_cluster_gives_the_local_pool_rows",
    )
    assert ("imports Dask", ("tls_address",)) in tls
    assert (
        heavy[
            "tests/harness/test_object_store.py::test_an_unreachable_endpoint_is_one_line_"
            "and_exit_2"
        ][0]
        == "starts moto's server (via s3_env)"
    )
    assert (
        heavy[
            "tests/harness/test_plugins.py::test_a_plugin_flies_by_jsbsim_and_one_that_"
            "raises_is_a_planner_error"
        ][0]
        == "flies JSBSim (run_encounter)"
    )
    assert "tests/test_layout.py::test_only_the_cli_names_a_flag" not in heavy


def test_the_tier_check_reads_marks_and_fixtures() -> None:
    conftest = """
import subprocess, sys
import pytest

@pytest.fixture(scope="session")
def flown():
    return subprocess.run([sys.executable, "-m", "harness.cli", "batch"])
"""
    module = """
import pytest
from subprocess import Popen
from harness.cli.main import main
slow = pytest.mark.slow

def start(tmp_path):
    return Popen(["python", "-m", "moto.server"])

def batch(out):
    return ["batch", "--out", out]

def test_flies_in_process():
    argv = [*batch("x"), "--force"]
    assert main(argv) == 0

def test_refused_in_process():
    assert main(["run", "x"]) == 2 and main(["validate", "x"]) == 0

def test_by_fixture(flown):
    pass

def test_by_helper():
    start(None)

@slow
def test_marked_by_alias(flown):
    pass

@pytest.mark.slow
def test_marked(flown):
    pass

def test_quick(tmp_path):
    assert "harness.cli" in str(tmp_path)  # names the CLI, starts nothing
"""
    suite = _TestSuite({"tests.x.conftest": conftest, "tests.x.test_y": module})
    assert suite.heavy_tests() == {
        "tests/x/test_y.py::test_by_fixture": ("starts the CLI (via flown)", False),
        "tests/x/test_y.py::test_by_helper": ("starts moto's server (via start)", False),
        "tests/x/test_y.py::test_flies_in_process": (
            "flies JSBSim (wellclear batch, in process)",
            False,
        ),
        "tests/x/test_y.py::test_marked_by_alias": ("starts the CLI (via flown)", True),
        "tests/x/test_y.py::test_marked": ("starts the CLI (via flown)", True),
    }
    marked = _TestSuite(
        {
            "tests.x.conftest": conftest,
            "tests.x.test_y": "import pytest\npytestmark = [pytest.mark.slow]\n" + module,
        }
    ).heavy_tests()
    assert len(marked) == 5 and all(slow for _, slow in marked.values())
    flies = _TestSuite({"tests.test_z": "import jsbsim\ndef test_a():\n    pass\n"})
    assert flies.heavy_tests() == {
        "tests/test_z.py::test_a": ("imports jsbsim (its module)", False)
    }


def test_every_heavy_test_is_in_the_slow_tier() -> None:
    unmarked = sorted(
        f"{test}: {why}" for test, (why, slow) in _suite().heavy_tests().items() if not slow
    )
    assert unmarked == []
