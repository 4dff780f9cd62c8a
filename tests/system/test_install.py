"""The project installs as one package, `quadflow`: a wheel and an editable install into fresh venvs add no other
top-level import name, the console script works, `quadflow.simulate` runs a diagram given as a path, as text and as
a dict, and a third-party block registered by entry point (group `quadflow.blocks`) is found.

The venvs do not see the base interpreter's site-packages (``python -m venv`` without
``--system-site-packages``): what the base interpreter has installed (an old setuptools without bdist_wheel, no
numpy at all) must not decide the result. They see the environment the tests run in instead, the one the
README's ``pip install -e ".[test]"`` filled: a ``.pth`` file in each venv lists that environment's
site-packages folders as plain paths (so its packages are importable, its own ``.pth`` hooks, such as the
editable finder of the quadflow under test, are not run). The build requirements (setuptools>=70.1, which builds
wheels without the ``wheel`` package) and quadflow's dependencies come from there: nothing is downloaded, and
the installs use ``--no-deps --no-build-isolation``. The names are compared with the venv's own before the
install. The one name an editable install adds besides ``quadflow`` is setuptools' finder module
``__editable___quadflow_*_finder``: it is the editable mechanism itself (a .pth file imports it to map
``quadflow`` onto the checkout), and is allowed by name."""
from __future__ import annotations

import json
import re
import shutil
import site
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
FINDER = re.compile(r"^__editable___quadflow_[\w.]+_finder$")
GENERIC = ["blocks", "runner", "fmu", "diagrams", "tests", "bench", "docs", "studies"]

NAMES = """
import importlib.util, json, pkgutil
names = sorted({m.name for m in pkgutil.iter_modules()})
found = [n for n in %r if importlib.util.find_spec(n) is not None]
print(json.dumps({"names": names, "generic": found}))
""" % (GENERIC,)

RUN = r"""
import json, sys
import yaml, quadflow
text = open(sys.argv[1]).read()
runs = [quadflow.simulate(sys.argv[1]), quadflow.simulate(text), quadflow.simulate(yaml.safe_load(text))]
print(json.dumps({"file": quadflow.__file__, "finals": [float(r["lag.out"][-1]) for r in runs]}))
"""

DIAGRAM = """diagram: lag
solver: {method: rk4, step: 0.01, stop: 2}
blocks:
  src: {type: Step, time: 0}
  lag: {type: TransferFunction, num: [1], den: [0.5, 1]}
connections: [src.out -> lag.in]
log: [lag.out]
"""

PLUGIN_PYPROJECT = """[build-system]
requires = ["setuptools>=64"]
build-backend = "setuptools.build_meta"

[project]
name = "qf-plugin-test"
version = "1.0"

[project.entry-points."quadflow.blocks"]
twice = "qf_plugin_test:Twice"

[tool.setuptools]
py-modules = ["qf_plugin_test"]
"""
PLUGIN = '''from quadflow import Block, Port


class Twice(Block):
    """y = 2 u (a third-party block)."""

    inputs = (Port("in"),)
    outputs = (Port("out"),)

    def output(self, t, u):
        return 2.0 * u
'''


def sh(*cmd, cwd=None) -> str:
    r = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, cwd=cwd, timeout=600)
    assert r.returncode == 0, f"{' '.join(map(str, cmd))}\n{r.stdout}\n{r.stderr}"
    return r.stdout


def source_copy(dest: Path) -> Path:
    """The project's files (what git tracks, or the tree without build leftovers) copied to ``dest``."""
    try:
        files = sh("git", "-C", ROOT, "ls-files", "--cached", "--others", "--exclude-standard").split("\n")
    except AssertionError:
        files = [str(p.relative_to(ROOT)) for p in ROOT.rglob("*") if p.is_file()]
    for f in files:
        if not f or f.startswith((".git/", "build/")) or ".egg-info" in f or "__pycache__" in f:
            continue
        src = ROOT / f
        if src.is_file():
            (dest / f).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / f)
    return dest


def running_site_packages() -> list[str]:
    """The site-packages folders of the environment running the tests, in their order on sys.path."""
    dirs = set(site.getsitepackages())
    if site.ENABLE_USER_SITE:
        dirs.add(site.getusersitepackages())
    return [p for p in sys.path if p in dirs and Path(p).is_dir()]


def build_backend_problem() -> str:
    """Why the running environment cannot build a wheel without build isolation ('' when it can)."""
    try:
        import setuptools
    except ImportError:
        return "setuptools is not installed in the environment running the tests"
    from importlib.util import find_spec
    if find_spec("setuptools.command.bdist_wheel") is None and find_spec("wheel") is None:
        return (f"setuptools {setuptools.__version__} in the environment running the tests has no bdist_wheel "
                f"(and the wheel package is absent): install the test extra, pip install -e \".[test]\"")
    return ""


def venv(path: Path) -> Path:
    """A fresh venv that sees the running environment's packages, not the base interpreter's."""
    sh(sys.executable, "-m", "venv", "--without-pip", path)
    py = path / "bin" / "python"
    purelib = sh(py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])").strip()
    Path(purelib, "_quadflow_test_environment.pth").write_text("\n".join(running_site_packages()) + "\n")
    seen = json.loads(sh(py, "-c", "import json, sys; print(json.dumps(sys.path))"))
    base = [p for p in site.getsitepackages(prefixes=[sys.base_prefix]) if p not in running_site_packages()]
    assert not set(base) & set(seen), f"the venv sees the base interpreter's packages: {set(base) & set(seen)}"
    return py


def names(python: Path) -> dict:
    return json.loads(sh(python, "-c", NAMES))


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    problem = build_backend_problem()
    if problem:
        pytest.skip(problem)
    base = tmp_path_factory.mktemp("install")
    src = source_copy(base / "src")
    dist = base / "dist"
    sh(sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", dist, src)
    wheel = next(dist.glob("quadflow-*.whl"))
    (base / "lag.yaml").write_text(DIAGRAM)
    return base, src, wheel


@pytest.mark.parametrize("kind", ["wheel", "editable"])
def test_only_quadflow_lands_at_the_top_and_it_runs(built, kind):
    base, src, wheel = built
    py = venv(base / f"venv-{kind}")
    before = names(py)
    if "quadflow" in before["names"]:
        pytest.skip("the environment running the tests has quadflow installed as a regular package (not "
                    "editable), which its site-packages would show to the venv")
    target = [wheel] if kind == "wheel" else ["-e", src]
    sh(py, "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation", *target)
    after = names(py)
    new = set(after["names"]) - set(before["names"])
    allowed = {"quadflow"} | {n for n in new if kind == "editable" and FINDER.match(n)}
    assert new <= allowed, new      # (an editable quadflow is served by the finder, so pkgutil does not list it)
    assert set(after["generic"]) == set(before["generic"]), after["generic"]     # no blocks, runner, fmu ...
    # the console script, and the API on a diagram given as a path, as text and as a dict
    assert sh(py.parent / "quadflow", "--version").strip() == "quadflow 0.1.0"
    out = json.loads(sh(py, "-c", RUN, base / "lag.yaml").strip().splitlines()[-1])
    inside = (base / f"venv-{kind}") if kind == "wheel" else src
    assert Path(out["file"]).resolve().is_relative_to(inside.resolve()), out["file"]
    assert out["finals"] == [out["finals"][0]] * 3 and abs(out["finals"][0] - (1 - 2.718281828459045 ** -4)) < 1e-6


def test_a_third_party_block_registered_by_entry_point_is_found(built):
    base, _src, wheel = built
    py = venv(base / "venv-plugin")
    sh(py, "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation", wheel)
    plugin = base / "plugin"
    plugin.mkdir()
    (plugin / "pyproject.toml").write_text(PLUGIN_PYPROJECT)
    (plugin / "qf_plugin_test.py").write_text(PLUGIN)
    sh(py, "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation", plugin)
    listing = sh(py.parent / "quadflow", "blocks", "Twice")
    assert "Twice: y = 2 u (a third-party block)." in listing
    d = base / "twice.yaml"
    d.write_text("diagram: t\nsolver: {method: rk4, step: 0.5, stop: 1}\nblocks:\n  c: {type: Constant, value: 3}\n"
                 "  x2: {type: Twice}\nconnections: [c.out -> x2.in]\nlog: [x2.out]\n")
    final = sh(py, "-c", f"import quadflow; print(quadflow.simulate({str(d)!r})['x2.out'][-1])").strip()
    assert float(final) == 6.0


def test_the_checkout_root_imports_under_any_folder_name(tmp_path):
    """pytest imports the checkout's __init__.py on its own (the folder is a package to it) under the folder's
    name, which may be no Python name at all (a clone into quadflow-main/): it must import all the same."""
    script = ("import importlib.util, sys\n"
              f"spec = importlib.util.spec_from_file_location('__init__', {str(ROOT / '__init__.py')!r})\n"
              "module = importlib.util.module_from_spec(spec)\n"
              "spec.loader.exec_module(module)\n"
              "assert callable(module.simulate) and issubclass(module.DiagramError, module.QuadflowError)\n")
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
