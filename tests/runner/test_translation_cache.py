"""The kernels' C translations kept on disk (runner/compiled/ctranslate/diskcache.py): a later process reuses
them, an edited kernel, a changed module constant or an edited callee is translated again, the generated C is
exactly the C without the cache, and an entry that is damaged or not the user's own is never used. A "fresh
process" is simulated by emptying the in-process memo and C names. References: the translation made with the
disk cache switched off."""
from __future__ import annotations

import importlib.util
import json
import os
import sys
from pathlib import Path

import pytest

from quadflow.runner.compiled.ctranslate import diskcache
from quadflow.runner.compiled.ctranslate import translate as tr

KERNELS = '''
GAIN = 2.0
OFFSET = (1.0, 3.0)


def helper(a, b):
    return a * GAIN + b


def lag(x, u):
    y = helper(x[0], u) - OFFSET[1]
    return (y, x[1] * 0.5)
'''


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """A private cache folder of this test's own, and a clean in-process memo."""
    monkeypatch.setenv("QUADFLOW_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(tr, "_MEMO", {})
    monkeypatch.setattr(tr, "_C_NAMES", {})
    fresh = []
    real = tr._Func.translate

    def counting(self):
        fresh.append(self.func.__name__)
        return real(self)
    monkeypatch.setattr(tr._Func, "translate", counting)
    return fresh


def _module(tmp_path: Path, text: str, name: str):
    """Import ``text`` as a module of its own file (a new name each time: a fresh import)."""
    path = tmp_path / f"{name}.py"
    path.write_text(text)
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


def _translate(mod, fresh_process: bool = True):
    if fresh_process:
        tr._MEMO.clear()
        tr._C_NAMES.clear()
    t = tr._Translator()
    t.function(mod.lag, (tr.Tup((tr.SCALAR, tr.SCALAR)), tr.SCALAR))
    return "\n".join(f.code for f in t.order), t.order


def _without_disk(monkeypatch, mod):
    with monkeypatch.context() as m:
        m.setattr(diskcache, "_folder", lambda: None)
        return _translate(mod)


def test_a_later_process_reuses_the_translation_and_its_c_is_the_same(tmp_path, cache, monkeypatch):
    mod = _module(tmp_path, KERNELS, "qf_tc_kernels_a")
    ref, ref_order = _without_disk(monkeypatch, mod)
    cache.clear()
    cold, _ = _translate(mod)
    assert cache == ["lag", "helper"]                        # translated, and stored
    cache.clear()
    warm, order = _translate(mod)
    assert cache == []                                       # every function from the disk
    assert warm == cold == ref
    assert [f.c_name for f in order] == [f.c_name for f in ref_order] == ["qf_helper", "qf_lag"]
    for a, b in zip(order, ref_order):
        assert (a.ret_type, a.ret_deps, a.arg_types, a.source, a.globals_read) == \
            (b.ret_type, b.ret_deps, b.arg_types, b.source, b.globals_read)
    files = list((tmp_path / "cache").glob("qf_tr_*.json"))
    assert len(files) == 2 and all(os.stat(f).st_mode & 0o077 == 0 for f in files)


def test_an_edited_kernel_misses(tmp_path, cache, monkeypatch):
    _translate(_module(tmp_path, KERNELS, "qf_tc_kernels_b"))
    edited = _module(tmp_path, KERNELS.replace("x[1] * 0.5", "x[1] * 0.25"), "qf_tc_kernels_b")
    cache.clear()
    code, _ = _translate(edited)
    assert cache == ["lag", "helper"]                        # the kernels of the edited file, translated again
    assert "0.25" in code and code == _without_disk(monkeypatch, edited)[0]


CALLEE = '''
from quadflow.blocks.core.kernel import kernel

SLOPE = 2.0


@kernel
def helper(a, b):
    return a * SLOPE + b
'''

CALLER = '''
from qf_tc_callee import helper


def lag(x, u):
    y = helper(x[0], u) - 3.0
    return (y, x[1] * 0.5)
'''


def test_an_edited_callee_of_another_file_misses_for_it_and_its_caller(tmp_path, cache, monkeypatch):
    _module(tmp_path, CALLEE, "qf_tc_callee")
    caller = _module(tmp_path, CALLER, "qf_tc_caller")
    _translate(caller)
    for edit in ("return a * SLOPE + b + 1.0", "return (a * SLOPE, b)"):
        _module(tmp_path, CALLEE.replace("return a * SLOPE + b", edit), "qf_tc_callee")
        if "(" in edit:                                      # the caller edited to take the new result
            text = CALLER.replace("y = helper(x[0], u) - 3.0", "h = helper(x[0], u)\n    y = h[0] - h[1]")
            expected = ["lag", "helper"]
        else:
            # the caller's file as it was: its entry is found, but the callee comes back changed, so the
            # caller is translated again (its C follows the callee's)
            text, expected = CALLER, ["helper", "lag"]
        caller = _module(tmp_path, text, "qf_tc_caller")
        cache.clear()
        code, _ = _translate(caller)
        assert cache == expected
        assert code == _without_disk(monkeypatch, caller)[0]
    cache.clear()
    assert _translate(caller)[0] == code and cache == []


def test_a_changed_module_constant_misses(tmp_path, cache, monkeypatch):
    mod = _module(tmp_path, KERNELS, "qf_tc_kernels_d")
    _translate(mod)
    for name, value, text in (("GAIN", 7.0, "7.0"), ("OFFSET", (1.0, 5.5), "5.5"), ("GAIN", 7, "7")):
        setattr(mod, name, value)
        cache.clear()
        code, _ = _translate(mod)
        assert cache, f"{name} = {value!r} reused a stale translation"
        assert text in code and code == _without_disk(monkeypatch, mod)[0]
    mod.GAIN, mod.OFFSET = 2.0, (1.0, 3.0)                   # back as it was: the first entries hold again
    cache.clear()
    code, _ = _translate(mod)
    assert cache == [] and code == _without_disk(monkeypatch, mod)[0]


def test_the_c_names_of_a_busier_process_are_its_own(tmp_path, cache, monkeypatch):
    """A process that already holds a function named qf_helper gets qf_helper_2, as without the cache."""
    mod = _module(tmp_path, KERNELS, "qf_tc_kernels_e")
    _translate(mod)
    other = _module(tmp_path, "def helper(a):\n    return a + 1.0\n", "qf_tc_kernels_e2")
    tr._MEMO.clear()
    tr._C_NAMES.clear()
    tr._Translator().function(other.helper, (tr.SCALAR,))
    code, order = _translate(mod, fresh_process=False)
    tr._MEMO.clear()
    tr._C_NAMES.clear()
    with monkeypatch.context() as m:
        m.setattr(diskcache, "_folder", lambda: None)
        tr._Translator().function(other.helper, (tr.SCALAR,))
        ref, _ = _translate(mod, fresh_process=False)
    assert code == ref and "qf_helper_2" in code


def test_a_damaged_or_foreign_entry_is_never_used(tmp_path, cache, monkeypatch):
    mod = _module(tmp_path, KERNELS, "qf_tc_kernels_f")
    ref, _ = _translate(mod)
    path = next(p for p in (tmp_path / "cache").glob("qf_tr_*.json") if "qf_lag" in p.read_text())
    outer = json.loads(path.read_text())
    body = json.loads(outer["body"])
    body["code"] = body["code"].replace("0.5", "9.5")
    path.write_text(json.dumps({"sha256": outer["sha256"], "body": json.dumps(body, sort_keys=True)}))
    cache.clear()
    assert _translate(mod)[0] == ref and cache == ["lag"]      # the checksum differs: translated again
    os.chmod(path, 0o666)                                      # writable by others: not trusted
    cache.clear()
    assert _translate(mod)[0] == ref and cache == ["lag"]
    path.unlink()
    path.symlink_to(tmp_path / "elsewhere.json")               # a link: never followed
    cache.clear()
    assert _translate(mod)[0] == ref and cache == ["lag"]


def test_the_flagship_c_is_the_same_with_and_without_the_cache(cache, monkeypatch):
    from quadflow.runner.api import compile as compile_plan
    from quadflow.runner.compiled import cgen
    root = Path(__file__).resolve().parents[2]
    plan = compile_plan(root / "diagrams" / "hybrid_flight.yaml")

    def generate():
        tr._MEMO.clear()
        tr._C_NAMES.clear()
        return cgen.generate(plan, plan.start_blocks()).source
    with monkeypatch.context() as m:
        m.setattr(diskcache, "_folder", lambda: None)
        ref = generate()
    cold = generate()
    cache.clear()
    warm = generate()
    assert cache == [] and warm == cold == ref
