"""Whether FMUs can be built on this machine: fmu/build.py's compiler ($CC, cc/gcc/clang, or the ziglang wheel)."""
from __future__ import annotations

import pytest

from quadflow.blocks.core.errors import FMUError
from quadflow.fmu.build import find_compiler


def have_compiler() -> bool:
    try:
        find_compiler()
    except FMUError:
        return False
    return True


needs_cc = pytest.mark.skipif(not have_compiler(), reason="no C compiler to build FMUs")


def no_compiler(monkeypatch) -> None:
    """Make this test's machine one without any C compiler: no $CC or $QUADFLOW_CC, nothing on PATH, no ziglang
    wheel, and the compiler search (runner/compiled/ccompile.py, cached per process) run afresh."""
    import shutil
    import sys

    from quadflow.runner.compiled import ccompile
    for name in ("CC", "QUADFLOW_CC"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setattr(shutil, "which", lambda *a, **k: None)
    monkeypatch.setitem(sys.modules, "ziglang", None)          # `import ziglang` raises ImportError
    monkeypatch.setattr(ccompile, "find_compiler", ccompile.find_compiler.__wrapped__)
