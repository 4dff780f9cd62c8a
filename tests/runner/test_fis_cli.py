"""`quadflow fis`: inputs by position or by name (--at), held inputs of a surface, suggestions for names, clean
errors on bad numbers, and the README's example."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from quadflow.blocks.fuzzy.fis_format import read_fis
from quadflow.runner.cli import main
from quadflow.runner.paper.fis_tools import surface_values

ROOT = Path(__file__).resolve().parents[2]
FIS = ROOT / "diagrams" / "supervisor.fis"


def run(capsys, *argv):
    code = main(["fis", *argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_eval_by_position_and_by_name_agree_with_the_engine(capsys):
    mode, config = read_fis(FIS).evaluate((30.0, -10.0, 15.0))
    code, out, _ = run(capsys, "eval", str(FIS), "30", "-10", "15")
    assert code == 0 and out == f"mode = {mode:.6g}\nconfig = {config:.6g}\n"
    code, out2, _ = run(capsys, "eval", str(FIS), "30", "--at", "disturbance=15", "--at", "roll_cmd=-10")
    assert code == 0 and out2 == out


@pytest.mark.parametrize("argv,words", [
    (["eval", "F", "30", "-10", "abc"], "input 'disturbance': 'abc' is not a number"),
    (["eval", "F", "30", "-10", "nan"], "input 'disturbance': expected a finite number, got 'nan'"),
    (["eval", "F", "30", "--at", "disturbence=15", "--at", "roll_cmd=0"], "unknown input 'disturbence'; did you mean disturbance?"),
    (["eval", "F", "30"], "no value for inputs roll_cmd, disturbance"),
    (["eval", "F", "1", "2", "3", "4"], "4 values given for 3 inputs"),
    (["eval", "F", "1", "--at", "pitch_cmd=2"], "input 'pitch_cmd' is given twice"),
    (["eval", "F", "1", "--at", "roll_cmd"], "--at expects name=value"),
    (["surface", "F", "--inputs", "pitch", "roll", "--output", "mode"], "unknown input 'pitch'; did you mean pitch_cmd?"),
    (["surface", "F", "--inputs", "pitch_cmd", "--output", "Mode"], "unknown output 'Mode'; did you mean mode? (names are case-sensitive)"),
    (["surface", "F", "--inputs", "pitch_cmd", "--output", "mode", "--at", "pitch_cmd=3"], "cannot also be held"),
    (["surface", "F", "--inputs", "pitch_cmd", "roll_cmd", "disturbance", "--output", "mode"], "one or two different inputs"),
])
def test_bad_input_is_one_clean_line(capsys, argv, words):
    code, _out, err = run(capsys, *[str(FIS) if a == "F" else a for a in argv])
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and "Traceback" not in err and "internal error" not in err
    assert words in lines[0] and str(FIS) in lines[0], lines[0]


def test_held_inputs_shape_the_surface():
    fis = read_fis(FIS)
    axes, z, held = surface_values(FIS, ["pitch_cmd", "roll_cmd"], "mode", {"disturbance": 10.0}, points=9)
    assert held == {"disturbance": 10.0}
    for j, r in enumerate(axes[1]):
        for i, p in enumerate(axes[0]):
            assert z[j][i] == pytest.approx(fis.evaluate((p, r, 10.0))[0], abs=1e-12)
    _a, z_mid, held_mid = surface_values(FIS, ["pitch_cmd", "roll_cmd"], "mode", points=9)
    assert held_mid == {"disturbance": 50.0}                  # surfview's default: the middle of the range
    assert not np.allclose(z, z_mid)                          # the held value matters (issue 17)
    axes1, z1, _h = surface_values(FIS, ["disturbance"], "config", {"pitch_cmd": 0, "roll_cmd": 0}, points=5)
    assert z1.shape == (5,) and z1[0] == pytest.approx(fis.evaluate((0, 0, 0))[1], abs=1e-12)


def test_the_readme_surface_example_works(tmp_path, capsys):
    readme = (ROOT / "README.md").read_text()
    line = next(l for l in readme.splitlines() if l.startswith("quadflow fis surface"))
    argv = line.split("#")[0].split()[2:]
    argv = [str(ROOT / a) if a.endswith(".fis") else a for a in argv] + ["--out", str(tmp_path / "s.svg")]
    code, out, err = run(capsys, *argv)
    assert code == 0, err
    assert (tmp_path / "s.svg").read_text()[:100].lstrip().startswith("<?xml")
