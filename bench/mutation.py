"""Mutation score of quadflow's core modules with cosmic-ray (docs/testing.md).

    nice -n 10 python bench/mutation.py [MODULE ...] [--jobs N] [--timeout S] [--survivors-of REPORT.json]
                                        [--no-select]

For each module (default: all of MODULES, smallest first) this clones the repository's HEAD (never the working
tree) into a temporary folder TMP/quadflow, checks that ``import quadflow`` under PYTHONPATH=TMP is the clone,
runs the module's targeted tests once unmutated (they must pass; the run's time sets the per-mutant timeout)
and once under coverage.py (which of them execute each line), then lets cosmic-ray mutate the clone's module in
place, one mutant at a time, and run against each the targeted tests that execute its changed lines (all of
them with --no-select; none for a line no test executes: survived). SIGTERM tallies the finished mutants.
It prints and writes (``--out``, default results/mutation/) per-module killed / survived / timeout counts, the
score, and each survivor: file:line, operator and diff. ``--survivors-of`` re-tests only an earlier report's
survivors (after kill tests were added; refused if the module's source changed since). Slow: not part of CI.
"""
from __future__ import annotations

import argparse
import ast
import datetime
import difflib
import json
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

# module (as cosmic-ray's module-path, relative to the checkout) -> the test files that exercise it, fastest and
# most discriminating first (pytest -x stops at the first failure)
MODULES = {
    "runner/plan/solvers.py": ["tests/runner/test_solvers.py", "tests/runner/test_mutants_solvers.py"],
    "runner/studies/study_design.py": ["tests/runner/test_mutants_study_design.py", "tests/runner/test_study.py"],
    # not the swept-sine tests: they exercise swept_sine.py, and one takes 40 s
    "runner/analysis/frequency.py": [f"tests/analysis/test_analysis_frequency.py::{t}" for t in (
        "test_margins_of_the_textbook_loop", "test_loop_analysis_of_the_textbook_diagram")] +
    ["tests/analysis/test_mutants_frequency.py"],
    "blocks/fuzzy/kernels.py": ["tests/blocks/test_fuzzy_engine.py", "tests/blocks/test_fuzzy_fis.py",
                                "tests/blocks/test_fuzzy_supervisor.py", "tests/blocks/test_mutants_kernels.py"],
    # the compiled fixed-step, variable-step and zero-crossing loops (test_tiers.py, every diagram, is too slow)
    "runner/compiled/cloops.py": ["tests/runner/test_solvers.py", "tests/runner/test_zero_crossings.py",
                         "tests/runner/test_time_events.py"],
    "blocks/control/pid.py": ["tests/blocks/test_mutants_pid.py", "tests/blocks/test_reference_control.py",
                              "tests/blocks/test_control.py"],
    "blocks/control/estimation.py": ["tests/blocks/test_mutants_estimation.py",
                                     "tests/blocks/test_reference_estimation.py", "tests/blocks/test_estimation.py",
                                     "tests/blocks/test_disturbance_detector.py"],
    "runner/interpreted/engine.py": ["tests/runner/test_engine.py", "tests/runner/test_time_events.py",
                         "tests/runner/test_zero_crossings.py", "tests/runner/test_nonfinite.py",
                         "tests/runner/test_solvers.py"],
    "runner/compiled/cgen.py": ["tests/runner/test_tiers.py", "tests/runner/test_cmath.py", "tests/runner/test_solvers.py",
                       "tests/runner/test_zero_crossings.py"],
    "runner/compiled/ctranslate": ["tests/runner/test_cmath.py", "tests/runner/test_tiers.py",
                          "tests/blocks/test_reference_nonlinear.py"],
}

# The operator set scored by default: cosmic-ray's core operators with one natural replacement per arithmetic,
# comparison and unary operator (as mutmut does), not all ten (x + y -> x << y, x | y, ...: on floats those raise
# TypeError at once and only inflate the score and the run time). --all-operators scores every operator.
KEEP = {
    "ReplaceBinaryOperator": {"Add_Sub", "Sub_Add", "Mul_Div", "Div_Mul", "FloorDiv_Div", "Mod_Div", "Pow_Mul",
                              "RShift_LShift", "LShift_RShift", "BitAnd_BitOr", "BitOr_BitAnd", "BitXor_BitAnd"},
    "ReplaceComparisonOperator": {"Eq_NotEq", "NotEq_Eq", "Lt_LtE", "Lt_GtE", "LtE_Lt", "LtE_Gt", "Gt_GtE",
                                  "Gt_LtE", "GtE_Gt", "GtE_Lt", "Is_IsNot", "IsNot_Is"},
    "ReplaceUnaryOperator": {"USub_UAdd", "UAdd_USub", "Delete_USub", "Delete_Not"},
}
procs: list[subprocess.Popen] = []      # the running cosmic-ray sessions, stopped on SIGTERM
stopping: list[bool] = []               # set by SIGTERM while they run: tally the finished mutants, then stop


def stop_sessions() -> None:
    """Stop the cosmic-ray sessions and the test runs they started (each in its own process group)."""
    for p in procs:
        for stat in Path("/proc").glob("[0-9]*/stat"):
            try:
                fields = stat.read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == p.pid:          # a child of the session: its test command's process group
                try:
                    os.killpg(int(stat.parent.name), signal.SIGTERM)
                except OSError:
                    pass
        p.terminate()


def kept(operator: str) -> bool:
    """Whether ``operator`` (e.g. core/ReplaceBinaryOperator_Add_Mul) is in the default operator set."""
    name = operator.split("/")[-1]
    family, _, pair = name.partition("_")
    return family not in KEEP or pair in KEEP[family]


def sh(cmd, env, cwd, **kw):
    """Run ``cmd`` (a list), raising with its output when it fails."""
    p = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True, **kw)
    if p.returncode != 0:
        raise RuntimeError(f"{shlex.join(cmd)} failed ({p.returncode}):\n{p.stdout[-3000:]}\n{p.stderr[-3000:]}")
    return p.stdout


def make_clone(tmp: Path) -> tuple[Path, dict]:
    """Clone HEAD into tmp/quadflow; the environment under which ``import quadflow`` is that clone."""
    clone = tmp / "quadflow"
    subprocess.run(["git", "clone", "-q", str(REPO), str(clone)], check=True)
    # no third-party pytest plugins (pytest-benchmark's import alone doubles a mutant's start-up); the unmutated
    # run checks that the tests pass without them
    env = dict(os.environ, PYTHONPATH=str(tmp), PYTHONDONTWRITEBYTECODE="1", QUADFLOW_CACHE=str(tmp / "cache"),
               MPLBACKEND="Agg", PYTEST_DISABLE_PLUGIN_AUTOLOAD="1")
    # PYTHONPATH comes before the editable install's finder (setuptools appends it to sys.meta_path); checked
    where = sh([sys.executable, "-c", "import quadflow; print(quadflow.__file__)"], env, clone).strip()
    if Path(where).resolve() != (clone / "__init__.py").resolve():
        raise RuntimeError(f"import quadflow resolves to {where}, not the clone {clone}")
    return clone, env


def test_command(tests: list[str], clone: Path) -> str:
    present = [t for t in tests if (clone / t.split("::")[0]).exists()]
    return f"{shlex.quote(sys.executable)} -m pytest -x -q -p no:cacheprovider -o addopts=-ra " + " ".join(present)


def config_text(module: str, command: str, timeout: float, exclude: list[str]) -> str:
    return (f'[cosmic-ray]\nmodule-path = "{module}"\ntimeout = {timeout:.0f}\nexcluded-modules = []\n'
            f'test-command = {json.dumps(command)}\n\n[cosmic-ray.distributor]\nname = "local"\n\n'
            f'[cosmic-ray.filters.operators-filter]\nexclude-operators = {json.dumps(exclude)}\n')


# ------------------------------------------------------------------------------------ coverage-guided selection
# Each mutant runs only the targeted tests that execute its line (docs/testing.md, "Test selection"): one run
# of the targeted tests under coverage.py, with a dynamic context per test, maps each line of the module to the
# tests that executed it; the test command is this script (--run-selected), which finds the mutated lines by
# diffing the module against a pristine copy and runs only their tests.

def module_files(clone: Path, module: str) -> list[str]:
    """The module's files (relative to the clone): the file, or every .py file under a package folder."""
    p = clone / module
    return [module] if p.is_file() else sorted(str(f.relative_to(clone)) for f in p.rglob("*.py"))


def _context_plugin(cov):
    """The pytest plugin of the coverage run: the dynamic context is the test's node id during its setup, call and
    teardown, a wider scope's fixture's own name while it is set up (its lines serve every test that uses it),
    and "" outside any test (collection, imports)."""

    import pytest

    class ContextPlugin:
        def __init__(self):
            self.stack, self.items = [""], []

        def _switch(self, ctx):
            cov.switch_context(ctx)

        def pytest_collection_finish(self, session):
            self.items = [(it.nodeid, list(getattr(it, "fixturenames", ()))) for it in session.items]

        @pytest.hookimpl(hookwrapper=True)
        def pytest_runtest_protocol(self, item, nextitem):
            self.stack.append(item.nodeid)
            self._switch(item.nodeid)
            try:
                yield
            finally:
                self.stack.pop()
                self._switch(self.stack[-1])

        @pytest.hookimpl(hookwrapper=True)
        def pytest_fixture_setup(self, fixturedef, request):
            if fixturedef.scope == "function":
                yield
                return
            ctx = f"fixture\t{fixturedef.argname}\t{fixturedef.baseid}"
            self.stack.append(ctx)
            self._switch(ctx)
            try:
                yield
            finally:
                self.stack.pop()
                self._switch(self.stack[-1])
    return ContextPlugin()


def _covmap_main(out: str, files: list[str], pytest_args: list[str]) -> int:
    """(In the clone, as a child process.) Run pytest under coverage and write, per file, each executed line's
    tests (indices into the run's test list; -1: executed outside any test) and the first lines of the functions
    whose source was read (the kernel translator and inliner read a kernel's text and run it as C or generated
    Python, which coverage does not see)."""
    import inspect

    import coverage
    paths = {str(Path(f).resolve()): f for f in files}
    sourced: set[tuple[str, int]] = set()
    getsourcelines = inspect.getsourcelines

    def recording(obj):
        code = getattr(inspect.unwrap(obj), "__code__", None) if callable(obj) else None
        if code is not None and str(Path(code.co_filename).resolve()) in paths:
            sourced.add((paths[str(Path(code.co_filename).resolve())], code.co_firstlineno))
        return getsourcelines(obj)
    inspect.getsourcelines = recording     # inspect.getsource calls it too
    cov = coverage.Coverage(data_file=None, include=list(paths), config_file=False)
    sys.path[0] = os.getcwd()         # as `python -m pytest` has it
    cov.start()
    import pytest
    plugin = _context_plugin(cov)
    try:
        code = pytest.main(pytest_args, plugins=[plugin])
    finally:
        cov.stop()
    inspect.getsourcelines = getsourcelines
    index = {nodeid: i for i, (nodeid, _) in enumerate(plugin.items)}
    data = cov.get_data()
    lines: dict[str, dict[int, list[int]]] = {f: {} for f in files}
    for measured in data.measured_files():
        f = paths.get(str(Path(measured).resolve()))
        if f is None:
            continue
        for lineno, contexts in data.contexts_by_lineno(measured).items():
            tests: set[int] = set()
            for ctx in contexts:
                if ctx in index:
                    tests.add(index[ctx])
                elif ctx.startswith("fixture\t"):     # every test that uses the fixture, under its scope
                    _, name, base = ctx.split("\t")
                    tests |= {i for i, (nodeid, names) in enumerate(plugin.items)
                              if name in names and nodeid.startswith(base)}
                else:
                    tests.add(-1)
            lines[f][lineno] = sorted(tests)
    Path(out).write_text(json.dumps({"tests": [nodeid for nodeid, _ in plugin.items], "lines": lines,
                                     "sourced": sorted(sourced)}))
    return int(code)


def _header_end(node) -> int:
    """The last line of a statement's own text: a simple statement's last line; a compound statement's header
    (decorators, `def ...:`, `if ...:`, `except ...:`), up to its first inner statement."""
    body = getattr(node, "body", None)
    if isinstance(body, list) and body and isinstance(body[0], ast.AST) and hasattr(body[0], "lineno"):
        return max(node.lineno, body[0].lineno - 1)
    return node.end_lineno


def _start(node) -> int:
    return min([node.lineno] + [d.lineno for d in getattr(node, "decorator_list", ())])


def line_selection(source: str, covered: dict[int, list[int]], translated: set[int], referenced_elsewhere,
                   n_tests: int) -> dict[int, list[int] | str]:
    """For each line of a module's source: "all" (run every targeted test) or the tests to run (indices).

    - a line whose statement runs at import (module level or a class body: defs, decorators, default values,
      constants) or that ran outside any test: all tests (every test imports the module);
    - a line in a function body: the tests that executed any line of its statement (a multi-line statement is
      reported by coverage on one of its lines, a compound one by its header);
    - in a function whose text the kernel translator reads (``translated``: @kernel, a Kernels(...) argument, or
      read during the coverage run), which may run as C or inlined Python that coverage does not see: also the
      tests that executed a line naming the function in the module (where a block takes it as its kernel, or
      another kernel calls it), transitively; all tests if it is named at import time or in another file."""
    tree = ast.parse(source)
    nlines = source.count("\n") + 1
    owner: dict[int, tuple] = {}       # line -> (innermost statement, enclosing function chain)

    def visit(node, funcs):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.stmt, ast.excepthandler)) or (hasattr(ast, "match_case") and
                                                                     isinstance(child, ast.match_case)):
                if hasattr(child, "lineno"):
                    for ln in range(_start(child), _header_end(child) + 1):
                        owner[ln] = (child, funcs)
                inner = funcs + (child,) if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)) else funcs
                visit(child, inner)
            else:
                visit(child, funcs)
    visit(tree, ())

    def stmt_tests(node) -> set[int] | None:
        tests: set[int] = set()
        for ln in range(_start(node), _header_end(node) + 1):
            got = covered.get(ln, ())
            if -1 in got:
                return None
            tests.update(got)
        return tests

    top_funcs = {n.name: n for n in tree.body if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))}
    names_at: dict[str, list[int]] = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Name) and isinstance(node.ctx, ast.Load) and node.id in top_funcs:
            names_at.setdefault(node.id, []).append(node.lineno)
    memo: dict[str, set[int] | None] = {}

    def reached(name, seen) -> set[int] | None:
        """The tests that may run the translated function ``name`` (None: all)."""
        if name in memo:
            return memo[name]
        if name in seen:
            return set()
        f = top_funcs[name]
        if referenced_elsewhere(name):
            return None
        tests: set[int] = set()
        for ln in range(_start(f), f.end_lineno + 1):      # executed as Python
            tests.update(t for t in covered.get(ln, ()) if t >= 0)
        for ln in names_at.get(name, ()):
            if _start(f) <= ln <= f.end_lineno:
                continue
            got = of_line(ln, seen | {name})
            if got is None:
                memo[name] = None
                return None
            tests |= got
        memo[name] = tests
        return tests

    def of_line(ln, seen=frozenset()) -> set[int] | None:
        if ln not in owner:
            return None
        node, funcs = owner[ln]
        if not funcs:
            return None       # runs at import
        tests = stmt_tests(node)
        if tests is None:
            return None
        top = funcs[0]
        if top.name in top_funcs and top_funcs[top.name] is top and _start(top) in translated:
            more = reached(top.name, seen)
            if more is None:
                return None
            tests |= more
        return tests

    out: dict[int, list[int] | str] = {}
    for ln in range(1, nlines + 1):
        got = of_line(ln)
        out[ln] = "all" if got is None or len(got) == n_tests else sorted(got)
    return out


def translated_functions(source: str, sourced: set[int]) -> set[int]:
    """First lines (decorators included) of the module's top-level functions the kernel translator may read:
    decorated with ``kernel``, given to a Kernels(...) call, or read during the coverage run."""
    tree = ast.parse(source)
    given = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and getattr(node.func, "id", getattr(node.func, "attr", None)) == "Kernels":
            given |= {a.id for a in list(node.args) + [k.value for k in node.keywords] if isinstance(a, ast.Name)}
    out = set()
    for f in tree.body:
        if not isinstance(f, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        marks = {getattr(d.func if isinstance(d, ast.Call) else d, "id", None) for d in f.decorator_list} | \
                {getattr(d.func if isinstance(d, ast.Call) else d, "attr", None) for d in f.decorator_list}
        if "kernel" in marks or f.name in given or {f.lineno, _start(f)} & sourced:
            out.add(_start(f))
    return out


def build_selection(module: str, tests: list[str], clone: Path, env: dict, work: Path, log) -> dict:
    """Run the targeted tests once under coverage in ``clone`` and return the selection: the test node ids in
    run order, and per file of the module, per line, "all" or the indices of the tests to run."""
    files = module_files(clone, module)
    present = [t for t in tests if (clone / t.split("::")[0]).exists()]
    out = work / "covmap.json"
    t0 = time.monotonic()
    cenv = dict(env, QUADFLOW_CACHE=str(work / "covcache"))     # a fresh cache: every kernel translated
    p = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--covmap", str(out), *files, "--",
                        "-q", "-p", "no:cacheprovider", "-o", "addopts=-ra", *present],
                       env=cenv, cwd=clone, capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError(f"{module}: the coverage run failed ({p.returncode}):\n{p.stdout[-3000:]}\n"
                           f"{p.stderr[-3000:]}")
    raw = json.loads(out.read_text())
    ids = raw["tests"]
    # every node id must select exactly itself when given to pytest (else a mutant's run could fail on a bad id)
    listed = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider",
                             "-o", "addopts=", *ids], env=env, cwd=clone, capture_output=True, text=True)
    got = [ln for ln in listed.stdout.splitlines() if "::" in ln]
    if listed.returncode != 0 or got != ids:
        raise RuntimeError(f"{module}: the tests' node ids do not collect as themselves:\n{listed.stdout[-2000:]}")
    others = [f for f in clone.rglob("*.py") if str(f.relative_to(clone)) not in files]
    texts: list[str] = []

    def referenced_elsewhere(name):
        if not texts:
            texts.extend(f.read_text(errors="replace") for f in others)
        word = re.compile(rf"\b{re.escape(name)}\b")
        return any(word.search(t) for t in texts)
    sourced: dict[str, set[int]] = {}
    for f, first in raw["sourced"]:
        sourced.setdefault(f, set()).add(first)
    selection = {}
    for f in files:
        text = (clone / f).read_text()
        covered = {int(k): v for k, v in raw["lines"].get(f, {}).items()}
        sel = line_selection(text, covered, translated_functions(text, sourced.get(f, set())),
                             referenced_elsewhere, len(ids))
        selection[f] = sel
        log(f"[{module}] {f}: {len(ids)} tests; lines that select all of them {sum(v == 'all' for v in sel.values())}"
            f", some {sum(v not in ('all', []) for v in sel.values())}, none {sum(v == [] for v in sel.values())}; "
            f"coverage run {time.monotonic() - t0:.0f} s")
    return {"tests": ids, "args": present, "lines": selection}


def changed_lines(old: str, new: str) -> list[int]:
    """The lines of ``old`` (1-based) that ``new`` changes, deletes or inserts next to."""
    a, b = old.splitlines(), new.splitlines()
    out: set[int] = set()
    for tag, i1, i2, _, _ in difflib.SequenceMatcher(None, a, b, autojunk=False).get_opcodes():
        if tag in ("replace", "delete"):
            out.update(range(i1 + 1, i2 + 1))
        elif tag == "insert":
            out.update({max(i1, 1), min(i1 + 1, len(a))})
    return sorted(out)


def _run_selected_main(selection_file: str) -> int:
    """(The test command of a mutant, run by cosmic-ray in the clone.) Run the tests that execute the mutated
    lines; none: exit 0 (survived: no test runs the line)."""
    s = json.loads(Path(selection_file).read_text())
    chosen: set[int] = set()
    everything = False
    where = []
    for f, spec in s["files"].items():
        old, new = Path(spec["pristine"]).read_text(), Path(spec["path"]).read_text()
        if old == new:
            continue
        for ln in changed_lines(old, new):
            sel = spec["lines"].get(str(ln), "all")
            where.append(f"{f}:{ln}")
            if sel == "all":
                everything = True
            else:
                chosen.update(sel)
    if not where:
        everything = True        # no change seen: run them all
    args = s["args"] if everything else [s["tests"][i] for i in sorted(chosen)]
    print(f"qf-selected: {'all' if everything else len(chosen)} of {len(s['tests'])} tests for "
          f"{', '.join(where) or 'no changed line'}", flush=True)
    if not args:
        print("qf-selected: no test executes the mutated line(s): survived without a run", flush=True)
        return 0
    sys.path[0] = os.getcwd()         # as `python -m pytest` has it
    import pytest
    return int(pytest.main(s["options"] + args))


def run_module(module: str, tmp: Path, out: Path, jobs: int, timeout: float | None, all_operators: bool, log,
               previous: dict | None = None, select: bool = True) -> dict:
    """Mutate ``module`` in clones under ``tmp`` (one per job) and return its counts and survivors; with
    ``previous`` (an earlier report of the same source) only its survivors are tested again."""
    from cosmic_ray.plugins import operator_names
    from cosmic_ray.work_db import WorkDB, use_db
    from cosmic_ray.work_item import WorkerOutcome, WorkResult

    clones = []
    for k in range(jobs):
        (tmp / f"w{k}").mkdir()
        clones.append(make_clone(tmp / f"w{k}"))
    clone, env = clones[0]
    head = sh(["git", "rev-parse", "--short", "HEAD"], env, clone).strip()
    source = sh(["git", "rev-parse", f"HEAD:{module}"], env, clone).strip()
    if previous is not None and previous.get("source") != source:
        raise RuntimeError(f"{module} changed since the report given to --survivors-of (tree or blob "
                           f"{previous.get('source')} then, {source} now): run the whole module")
    again = {(s["where"].split(":")[0], s["operator"], s["occurrence"]) for s in previous["survivors"]} \
        if previous is not None else None
    command = test_command(MODULES[module], clone)
    log(f"[{module}] clone {clone} (HEAD {head}); tests: {command.split('cacheprovider ', 1)[1]}")
    t0 = time.monotonic()
    base = subprocess.run(shlex.split(command), env=env, cwd=clone, capture_output=True, text=True)
    baseline = time.monotonic() - t0
    if base.returncode != 0:
        raise RuntimeError(f"{module}: the tests fail unmutated:\n{base.stdout[-3000:]}")
    limit = timeout or max(30.0, 3 * baseline)
    exclude = [] if all_operators else [f"^{re.escape(op)}$" for op in operator_names() if not kept(op)]
    log(f"[{module}] unmutated tests pass in {baseline:.1f} s; timeout per mutant {limit:.0f} s")

    selection = None
    if select:
        (tmp / "cov").mkdir()
        selection = build_selection(module, MODULES[module], clone, env, tmp / "cov", log)

    planned = 0
    for k, (c, e) in enumerate(clones):
        cfg = c.parent / "cr.toml"
        db = c.parent / "session.sqlite"
        run = command
        if selection is not None:      # this script picks each mutant's tests (_run_selected_main)
            files = {}
            for f, lines in selection["lines"].items():
                pristine = c.parent / "pristine" / f
                pristine.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy(c / f, pristine)
                files[f] = {"path": str(c / f), "pristine": str(pristine), "lines": lines}
            (c.parent / "selection.json").write_text(json.dumps(
                {"tests": selection["tests"], "args": selection["args"], "files": files,
                 "options": ["-x", "-q", "-p", "no:cacheprovider", "-o", "addopts=-ra"]}))
            run = shlex.join([sys.executable, str(Path(__file__).resolve()), "--run-selected",
                              str(c.parent / "selection.json")])
        cfg.write_text(config_text(module, run, limit, exclude))
        sh(["cosmic-ray", "init", str(cfg), str(db)], e, c)
        sh(["cr-filter-operators", str(db), str(cfg)], e, c)
        with use_db(str(db), WorkDB.Mode.open) as wdb:
            pending = sorted(wdb.pending_work_items, key=key_of)
            if again is not None:       # only the earlier survivors
                for item in pending:
                    if key_of(item) not in again:
                        wdb.set_result(item.job_id, WorkResult(worker_outcome=WorkerOutcome.SKIPPED,
                                                               output="not an earlier survivor"))
                pending = [item for item in pending if key_of(item) in again]
            for i, item in enumerate(pending):   # this clone does every jobs-th mutant
                if i % jobs != k:
                    wdb.set_result(item.job_id, WorkResult(worker_outcome=WorkerOutcome.SKIPPED,
                                                           output="other job"))
                else:
                    planned += 1
    t0 = time.monotonic()
    procs[:] = [subprocess.Popen(["cosmic-ray", "exec", str(c.parent / "cr.toml"), str(c.parent / "session.sqlite")],
                              env=e, cwd=c, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
             for c, e in clones]
    for p in procs:
        _, err = p.communicate()
        if p.returncode != 0 and not stopping:
            raise RuntimeError(f"{module}: cosmic-ray exec failed:\n{err[-3000:]}")
    procs.clear()
    for k, (c, _) in enumerate(clones):      # the raw sessions, for cr-report or cr-html
        shutil.copy(c.parent / "session.sqlite", out / f"{module.replace('/', '_').removesuffix('.py')}.{k}.sqlite")

    minutes = (time.monotonic() - t0) / 60
    counts, survivors = tally([c.parent / "session.sqlite" for c, _ in clones])
    tested = counts["killed"] + counts["survived"] + counts["timeout"] + counts["incompetent"]
    retested = None
    if previous is not None:    # the mutants killed before stay killed: the source is the same, tests were added
        retested = counts["killed"] + counts["timeout"] + counts["survived"]
        for name in ("killed", "timeout", "incompetent"):
            counts[name] += previous[name]
    mutants = counts["killed"] + counts["survived"] + counts["timeout"]
    score = 100.0 * (counts["killed"] + counts["timeout"]) / mutants if mutants else float("nan")
    return {"module": module, "head": head, "source": source, "retested_survivors_of": previous and
            previous["head"], "retested": retested, "mutants": mutants, **counts, "score": round(score, 1),
            "date": datetime.date.today().isoformat(), "minutes": round(minutes, 1),
            "seconds_per_mutant": round(60 * minutes * jobs / tested, 2) if tested else None,
            "timeout_s": round(limit), "command": command.split(" -m ", 1)[1], "operators":
            "all" if all_operators else "default",
            "planned": planned, "stopped": bool(stopping),
            "selection": "coverage" if select else "none", "unexecuted_survivors":
            sum(s["tests_run"] == 0 for s in survivors), "survivors": survivors}


def tally(sessions: list[Path]) -> tuple[dict, list[dict]]:
    """Counts (killed, survived, timeout, incompetent) and survivors of cosmic-ray sessions; skipped items
    (operators left out, another job's) are not counted."""
    from cosmic_ray.work_db import WorkDB, use_db
    from cosmic_ray.work_item import TestOutcome, WorkerOutcome

    counts = {"killed": 0, "survived": 0, "timeout": 0, "incompetent": 0}
    survivors = []
    for db in sessions:
        with use_db(str(db), WorkDB.Mode.open) as wdb:
            done = wdb.completed_work_items
        for item, result in done:
            if result.worker_outcome == WorkerOutcome.SKIPPED:
                continue
            if result.test_outcome == TestOutcome.SURVIVED:
                counts["survived"] += 1
                m = item.mutations[0]
                picked = re.search(r"qf-selected: (all|\d+) of (\d+) tests", result.output or "")
                run = None if picked is None else int(picked[2]) if picked[1] == "all" else int(picked[1])
                survivors.append({"where": f"{m.module_path}:{m.start_pos[0]}",
                                  "operator": m.operator_name.removeprefix("core/"),
                                  "occurrence": m.occurrence, "tests_run": run, "diff": result.diff})
            elif result.test_outcome == TestOutcome.KILLED:
                counts["timeout" if result.output == "timeout" else "killed"] += 1
            else:
                counts["incompetent"] += 1
    survivors.sort(key=lambda s: (s["where"].split(":")[0], int(s["where"].split(":")[1]), s["operator"]))
    return counts, survivors


def key_of(item):
    m = item.mutations[0]
    return (str(m.module_path), m.operator_name.removeprefix("core/"), m.occurrence)


def report_text(r: dict) -> str:
    lines = [f"## {r['module']}: {r['score']} % killed ({r['killed']} killed, {r['timeout']} timeouts, "
             f"{r['survived']} survived of {r['mutants']}; {r['incompetent']} incompetent) at {r['head']}, "
             f"{r['date']}, {r['minutes']} min", f"command: {r['command']}", ""]
    if r.get("retested_survivors_of"):
        lines[1:1] = [f"(the {r['retested']} survivors of the run at {r['retested_survivors_of']} tested again; "
                      f"the source is the same)"]
    if r.get("stopped"):
        lines[1:1] = [f"STOPPED (SIGTERM) after {r['killed'] + r['timeout'] + r['survived'] + r['incompetent']} "
                      f"of the {r['planned']} mutants planned: a partial score (cosmic-ray takes the mutants in "
                      f"random order, so those tested are a random sample)"]
    if r.get("selection") == "coverage":
        lines[1:1] = [f"each mutant ran the targeted tests that execute its line (coverage); "
                      f"{r['seconds_per_mutant']} s a mutant; {r['unexecuted_survivors']} survivors on lines no "
                      f"test executes"]
    for s in r["survivors"]:
        ran = "" if s.get("tests_run") is None else f" ({s['tests_run']} tests run)" if s["tests_run"] else \
            " (no test executes it)"
        lines += [f"- {s['where']} {s['operator']} #{s['occurrence']}{ran}", "```diff", (s["diff"] or "").strip(),
                  "```"]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--run-selected"]:     # the test command of one mutant (internal)
        return _run_selected_main(argv[1])
    if argv[:1] == ["--covmap"]:           # the coverage run (internal)
        sep = argv.index("--")
        return _covmap_main(argv[1], argv[2:sep], argv[sep + 1:])
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("modules", nargs="*", metavar="MODULE", help=f"modules to mutate (default: all): "
                    f"{', '.join(MODULES)}")
    ap.add_argument("--jobs", type=int, default=1, help="mutants tested at once, each in its own clone (default 1)")
    ap.add_argument("--timeout", type=float, help="seconds per mutant's tests (default: 3x the unmutated run, "
                    "at least 30)")
    ap.add_argument("--all-operators", action="store_true", help="score every cosmic-ray operator, not the "
                    "default set (one replacement per arithmetic, comparison and unary operator)")
    ap.add_argument("--out", type=Path, default=Path("results/mutation"), help="where the reports are written "
                    "(default results/mutation/)")
    ap.add_argument("--keep", action="store_true", help="keep the temporary clones (their path is printed)")
    ap.add_argument("--survivors-of", type=Path, metavar="REPORT.json", help="test only this earlier report's "
                    "survivors again (one module; refused if its source changed)")
    ap.add_argument("--no-select", action="store_true", help="run every targeted test against every mutant "
                    "(default: only the tests that execute the mutated line, from one coverage run)")
    args = ap.parse_args(argv)
    previous = json.loads(args.survivors_of.read_text()) if args.survivors_of else None
    if previous is not None:
        args.modules = args.modules or [previous["module"]]
        if args.modules != [previous["module"]]:
            ap.error(f"--survivors-of {args.survivors_of} is a report of {previous['module']} only")
    unknown = [m for m in args.modules if m.rstrip("/") not in MODULES]
    if unknown:
        ap.error(f"unknown module(s) {', '.join(unknown)}; expected some of {', '.join(MODULES)}")
    if shutil.which("cosmic-ray") is None:
        ap.error("cosmic-ray is not installed: pip install -e \".[mutation]\"")
    args.out.mkdir(parents=True, exist_ok=True)

    def log(msg):
        print(msg, flush=True)

    def stop(*_):
        if not procs:
            sys.exit("stopped (SIGTERM); the clones are removed")
        log("stopping (SIGTERM): the finished mutants are tallied into a partial report")
        stopping.append(True)
        stop_sessions()
    signal.signal(signal.SIGTERM, stop)
    results = []
    for module in [m.rstrip("/") for m in args.modules] or list(MODULES):
        tmp = Path(tempfile.mkdtemp(prefix="qf-mutation-"))
        try:
            r = run_module(module, tmp, args.out, args.jobs, args.timeout, args.all_operators, log, previous,
                           select=not args.no_select)
        finally:
            if args.keep:
                log(f"[{module}] clones kept in {tmp}")
            else:
                shutil.rmtree(tmp, ignore_errors=True)
        results.append(r)
        stem = module.replace("/", "_").removesuffix(".py")
        (args.out / f"{stem}.json").write_text(json.dumps(r, indent=1))
        (args.out / f"{stem}.md").write_text(report_text(r))
        log(report_text(r))
        if stopping:
            break
    print(f"{'module':32} {'mutants':>7} {'killed':>6} {'survived':>8} {'timeout':>7} {'score':>6}")
    for r in results:
        print(f"{r['module']:32} {r['mutants']:7d} {r['killed']:6d} {r['survived']:8d} {r['timeout']:7d} "
              f"{r['score']:5.1f}%")
    return 1 if stopping else 0


if __name__ == "__main__":
    sys.exit(main())
