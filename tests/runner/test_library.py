"""The block library: built-in registry, installed plug-ins (entry points), and `check`'s rate report."""
from __future__ import annotations

import sys
import types
from pathlib import Path

import numpy as np

import quadflow.runner.model.library as library
from quadflow.blocks.core.base import Block, Port
from quadflow.runner.api import simulate
from quadflow.runner.cli import main

DATA = Path(__file__).parent / "data"


class _EntryPoint:
    def __init__(self, name, value, obj):
        self.name, self.value, self._obj = name, value, obj

    def load(self):
        return self._obj


def test_plugin_blocks_from_entry_point_group(monkeypatch, write):
    module = types.ModuleType("quadflow_test_plugin")

    class Negate(Block):
        """y = -u."""
        inputs = (Port("in"),)
        outputs = (Port("out"),)

        def output(self, t, u):
            return -u

    Negate.__module__ = module.__name__
    module.Negate = Negate
    monkeypatch.setitem(sys.modules, module.__name__, module)
    seen = []

    def fake_entry_points(group):
        seen.append(group)
        return [_EntryPoint("negate", "quadflow_test_plugin", module)]

    monkeypatch.setattr(library, "entry_points", fake_entry_points)
    monkeypatch.setattr(library, "_loaded", False)
    res = simulate(write("p.yaml", """
        diagram: plugin
        solver: {stop: 0.01, step: 0.01}
        blocks:
          c: {type: Constant, value: 3}
          n: {type: Negate}
        connections: [c.out -> n.in]
        log: [n.out]
        """))
    assert seen == ["quadflow.blocks"]
    assert np.allclose(res["n.out"], -3.0)


def test_check_reports_rates_and_crossings(capsys):
    assert main(["check", str(DATA / "multirate.yaml")]) == 0
    out = capsys.readouterr().out
    assert "time base: 1/7000 s per tick" in out
    assert "discrete 1/350 s (350 Hz)" in out and "discrete 1/1000 s (1000 Hz)" in out
    assert "plant.out (continuous) -> slow.in (discrete 1/350 s (350 Hz)): sampled at the destination's hits" in out
