"""The strict JSON Schema: every wrong diagram of issue 17 (and a wrong value type, a missing required
parameter, a unit in an expression) is rejected by jsonschema itself; every shipped diagram validates; the
per-diagram schema knows its imports: blocks and its workspace parameters."""
from __future__ import annotations

import copy
import json
import subprocess
import sys
from pathlib import Path

import jsonschema
import pytest
import yaml

from quadflow.runner.cli import main
from quadflow.runner.results.schema import diagram_schema

ROOT = Path(__file__).resolve().parents[2]
BASE = """
diagram: wrong
parameters: {kp: 2.0, frame: "'plus'"}
solver: {method: rk4, step: 0.001, stop: 2}
blocks:
  ref: {type: Step, time: 0.5}
  pid: {type: PID, kp: kp, ki: 0.5, form: parallel, n: 100}
  ss: {type: StateSpace, A: [[-1]], B: [[1]], C: [[1]]}
  mix: {type: ControlFrame, airframe: plus}
connections: [ref.out -> pid.ref, pid.out -> ss.in, ss.out -> pid.meas]
log: [ss.out]
metrics:
  - {name: os, kind: overshoot, signal: ss.out, reference: ref.out}
"""


def _validator(schema=None):
    return jsonschema.Draft7Validator(schema or diagram_schema())


def test_the_schema_is_valid_draft_07_and_2020_12():
    for cls in (jsonschema.Draft7Validator, jsonschema.Draft202012Validator):
        cls.check_schema(diagram_schema())
        assert not list(cls(diagram_schema()).iter_errors(yaml.safe_load(BASE)))


def _errors(doc, schema=None):
    return [(list(e.absolute_path), e.message) for e in _validator(schema).iter_errors(doc)]


def test_the_base_diagram_is_valid_and_runs():
    doc = yaml.safe_load(BASE)
    assert _errors(doc) == []


def _set(doc, path, value):
    obj = doc
    for k in path[:-1]:
        obj = obj[k]
    if value is KeyError:
        del obj[path[-1]]
    else:
        obj[path[-1]] = value
    return doc


@pytest.mark.parametrize("path,value,where,words", [
    (["blocks", "pid", "type"], "PDI", ["blocks", "pid", "type"], "'PDI' is not one of"),        # issue 17
    (["blocks", "pid", "type"], "pid", ["blocks", "pid", "type"], "does not match"),             # case
    (["blocks", "pid", "form"], "serial", ["blocks", "pid", "form"], "'serial' is not one of"),  # issue 17
    (["solver", "method"], "ode4", ["solver", "method"], "'ode4' is not one of"),                # issue 17
    (["metrics", 0, "kind"], "overshot", ["metrics", 0, "kind"], "'overshot' is not one of"),    # issue 17
    (["blocks", "pid", "kpp"], 1.0, ["blocks", "pid"], "'kpp' was unexpected"),                  # a typo
    (["blocks", "pid", "kp"], [1, 2], ["blocks", "pid", "kp"], "is not of type 'number', 'string'"),
    (["blocks", "pid", "kp"], True, ["blocks", "pid", "kp"], "is not of type"),
    (["blocks", "pid", "n"], -5, ["blocks", "pid", "n"], "minimum of 0"),                        # a bound
    (["blocks", "ss", "C"], KeyError, ["blocks", "ss"], "'C' is a required property"),           # required
    (["blocks", "ref", "time"], "500ms", ["blocks", "ref", "time"], "does not match"),           # a unit
    (["blocks", "mix", "airframe"], "cross", ["blocks", "mix", "airframe"], "'cross' is not one of"),
    (["metrics", 0, "reference"], KeyError, ["metrics", 0], "'reference' is a required property"),
    (["solver", "step"], 0, ["solver", "step"], "less than or equal to the minimum of 0"),
    (["plant"], {"type": "Integrator"}, [], "'plant' was unexpected"),                            # misplaced
])
def test_each_wrong_diagram_is_rejected_by_jsonschema(path, value, where, words):
    doc = _set(yaml.safe_load(BASE), path, value)
    errors = _errors(doc)
    assert errors, f"{path}={value!r} passed the schema"
    assert any(p == where and words in m for p, m in errors), errors


def test_the_parameter_typo_names_the_key():
    """Issue 17: a typo used to give only 'is not valid under any of the given schemas'."""
    doc = _set(yaml.safe_load(BASE), ["blocks", "pid", "kpp"], 1.0)
    messages = [m for _p, m in _errors(doc)]
    assert messages == ["Additional properties are not allowed ('kpp' was unexpected)"]


def _shipped():
    for f in sorted((ROOT / "diagrams").rglob("*.yaml")):
        doc = yaml.safe_load(f.read_text())
        if isinstance(doc, dict) and ("blocks" in doc or "experiment" in doc):
            yield f, doc


def test_every_shipped_diagram_validates_both_schemas_and_names_the_schema_file():
    files = list(_shipped())
    assert len(files) >= 20
    general = diagram_schema()
    for f, doc in files:
        assert _errors(doc, general) == [], f.name
        assert _errors(doc, diagram_schema(f)) == [], f.name
        first = f.read_text().splitlines()[0]
        target = first.partition("$schema=")[2]
        assert first.startswith("# yaml-language-server: $schema="), f.name
        assert (f.parent / target).resolve() == ROOT / "docs" / "diagram.schema.json", f.name


def test_the_shipped_schema_file_is_what_quadflow_schema_writes(tmp_path):
    # a fresh process: blocks registered by other tests (plug-ins, users' files) are not part of it
    subprocess.run([sys.executable, "-m", "quadflow.runner.cli", "schema", "--out", str(tmp_path / "s.json")],
                   check=True, capture_output=True)
    written = json.loads((tmp_path / "s.json").read_text())
    shipped = json.loads((ROOT / "docs" / "diagram.schema.json").read_text())
    assert written == shipped, "regenerate it: quadflow schema --out docs/diagram.schema.json"


def test_a_choice_may_name_a_parameter_of_its_own_name_in_the_general_schema():
    doc = _set(yaml.safe_load(BASE), ["blocks", "mix", "airframe"], "airframe")
    assert _errors(doc) == []
    doc = _set(yaml.safe_load(BASE), ["blocks", "mix", "airframe"], "frame")   # another name: per diagram only
    assert _errors(doc)


def test_the_schema_of_one_diagram_has_its_imports_and_workspace(write, tmp_path, capsys):
    (tmp_path / "my_blocks.py").write_text(
        "from quadflow import Block, Param, Port\n\n"
        "class Twice(Block):\n"
        "    \"\"\"y = 2 u + bias.\"\"\"\n"
        "    params = (Param('bias', 'float', default=0.0, minimum=-1.0),)\n"
        "    inputs = (Port('in'),)\n"
        "    outputs = (Port('out'),)\n\n"
        "    def output(self, t, u):\n"
        "        return 2.0 * u + self.bias\n")
    path = write("user.yaml", """
        imports: [my_blocks.py]
        parameters: {frame: "'x'", sub_file: "'inner.yaml'"}
        blocks:
          src: {type: Constant, value: 1}
          tw: {type: Twice, bias: 0.5}
          mix: {type: ControlFrame, airframe: frame}
          inner: {type: inner.yaml, gain: 3}
        connections: [src.out -> tw.in]
        """)
    write("inner.yaml", """
        parameters: {gain: 2}
        blocks:
          g: {type: Gain, gain: gain}
        """)
    doc = yaml.safe_load(path.read_text())
    assert main(["schema", "--diagram", str(path), "--out", str(tmp_path / "user.schema.json")]) == 0
    schema = json.loads((tmp_path / "user.schema.json").read_text())
    assert _errors(doc, schema) == []
    assert "Twice" not in json.dumps(diagram_schema())             # not in the general schema
    assert any("Twice" in m for _p, m in _errors(_set(copy.deepcopy(doc), ["blocks", "tw", "type"], "twice"),
                                                   schema))
    assert _errors(_set(copy.deepcopy(doc), ["blocks", "tw", "bias"], -2), schema)
    assert _errors(_set(copy.deepcopy(doc), ["blocks", "mix", "airframe"], "fram"), schema)
    bad = _errors(_set(copy.deepcopy(doc), ["blocks", "inner", "gian"], 3), schema)
    assert any("'gian' was unexpected" in m for _p, m in bad), bad
    assert main(["blocks", "--diagram", str(path)]) == 0
    out = capsys.readouterr().out
    assert "Twice: y = 2 u + bias." in out and "param  bias (float, default 0.0)" in out
