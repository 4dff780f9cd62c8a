"""An imports file rewritten at the same size and with the same mtime (an edit within the same second) is run
from its new text: the loader never takes a __pycache__ file, which Python trusts on size and whole-second
mtime only. Reference: the constant the new text returns."""
from __future__ import annotations

import os
import sys

from quadflow.runner.model.library import register_user_module

TEXT = '''
from quadflow.blocks.core.base import Block, Port, register


@register
class ReloadProbe{tag}(Block):
    """Test block: y = {value}."""
    outputs = (Port("out"),)

    def output(self, t):
        return {value}
'''


def test_a_same_size_same_mtime_rewrite_runs_the_new_text(tmp_path, monkeypatch):
    monkeypatch.setattr(sys, "dont_write_bytecode", False)        # let Python write the .pyc it would trust
    path = tmp_path / "probe_blocks.py"
    path.write_text(TEXT.format(tag="A", value="2.0"))
    stamp = (1_700_000_000, 1_700_000_000)
    os.utime(path, stamp)
    first = register_user_module(path)
    assert first.ReloadProbeA().output(0.0) == 2.0
    path.write_text(TEXT.format(tag="A", value="3.0"))               # same length, same mtime
    os.utime(path, stamp)
    second = register_user_module(path)
    assert second is not first and second.ReloadProbeA().output(0.0) == 3.0
