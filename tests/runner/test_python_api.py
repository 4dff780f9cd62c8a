"""The Python API a notebook user expects: a diagram as a path, text or dict; the builder; DataFrames, plots and
an HTML summary; every export format read back by its own library with names and values equal."""
from __future__ import annotations

import re
from pathlib import Path

import h5py
import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
import scipy.io
import yaml

import quadflow
from quadflow.runner.results.exports import matlab_names

ROOT = Path(__file__).resolve().parents[2]


def readme_first_example() -> str:
    """The README's first diagram (the YAML block under '## A diagram')."""
    text = (ROOT / "README.md").read_text()
    section = text[text.index("## A diagram"):]
    return re.search(r"```yaml\n(.*?)```", section, re.S).group(1)


def readme_python_snippet() -> str:
    text = (ROOT / "README.md").read_text()
    section = text[text.index("## A diagram"):]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_a_diagram_as_path_text_or_dict_gives_the_same_run(tmp_path):
    text = readme_first_example()
    path = tmp_path / "first_order.yaml"
    path.write_text(text)
    runs = [quadflow.simulate(path), quadflow.simulate(str(path)), quadflow.simulate(text),
            quadflow.simulate(yaml.safe_load(text))]
    t = runs[0].time
    for res in runs:
        assert np.array_equal(res.time, t) and np.array_equal(res["lag.out"], runs[0]["lag.out"])
    # tau = 0.5: the step response 1 - exp(-t / tau), RK4 at 1 ms
    assert np.max(np.abs(runs[0]["lag.out"] - (1 - np.exp(-t / 0.5)))) < 1e-9


def test_text_and_dict_find_their_subsystems_in_base(tmp_path):
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "gain2.yaml").write_text(
        "inports: [u]\noutports: [y]\nblocks:\n  g: {type: Gain, gain: 2}\nconnections: [in.u -> g.in, g.out -> out.y]\n")
    text = ("diagram: top\nsolver: {method: rk4, step: 0.1, stop: 1}\nblocks:\n  c: {type: Constant, value: 3}\n"
            "  s: {type: lib/gain2.yaml}\nconnections: [c.out -> s.u]\nlog: [s.g.out]\n")
    assert quadflow.simulate(text, base=tmp_path)["s.g.out"][-1] == 6.0
    assert quadflow.simulate(yaml.safe_load(text), base=tmp_path)["s.g.out"][-1] == 6.0
    with pytest.raises(quadflow.DiagramError, match="subsystem file not found"):
        quadflow.simulate(text)                       # relative to the current folder, where it is not


def build_first_order() -> quadflow.Diagram:
    d = quadflow.Diagram("first_order", description="a first-order lag driven by a step")
    d.parameters(tau=0.5, Ts="1/350")
    d.solver(method="rk4", step=0.001, stop=3)
    src = d.block("src", "Step", time=0)
    lag = d.block("lag", "TransferFunction", num=[1], den=["tau", 1])
    hold = d.block("hold", "ZeroOrderHold", sample_time="Ts")
    d.connect(src.out, lag.inp("in"))
    d.connect(lag.out, hold.inp("in"))
    d.log(src.out, lag.out, hold.out)
    d.plot("Step response", [src.out, lag.out], ylabel="y")
    return d


def test_the_builder_gives_the_yaml_diagram_and_the_same_results(tmp_path):
    yaml_doc = yaml.safe_load(readme_first_example())
    d = build_first_order()
    assert d.to_dict() == yaml_doc
    assert yaml.safe_load(d.to_yaml()) == yaml_doc
    saved = d.save(tmp_path / "built.yaml")
    a, b, c = quadflow.simulate(d), quadflow.simulate(saved), quadflow.simulate(readme_first_example())
    for label in ("src.out", "lag.out", "hold.out"):
        assert np.array_equal(a[label], c[label]) and np.array_equal(b[label], c[label])


def test_the_readme_python_snippet_is_the_readme_diagram(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    scope: dict = {}
    exec(readme_python_snippet(), scope)           # noqa: S102 - the README's own example
    assert scope["d"].to_dict() == yaml.safe_load(readme_first_example())
    assert np.array_equal(scope["res"]["lag.out"], quadflow.simulate(readme_first_example())["lag.out"])


def test_to_dataframe_plot_metrics_and_html(tmp_path):
    text = readme_first_example() + ("metrics:\n  - {name: final_lag, kind: final, signal: lag.out}\n"
                                     "  - {name: peak_src, kind: max_abs, signal: src.out}\n")
    res = quadflow.simulate(text)
    df = res.to_dataframe()
    assert list(df.columns) == ["src.out", "lag.out", "hold.out"] and df.index.name == "time"
    assert np.array_equal(df.index.to_numpy(), res.time) and np.array_equal(df["lag.out"].to_numpy(), res["lag.out"])
    assert list(res.to_dataframe(["lag.out"]).columns) == ["lag.out"]
    assert res.metrics["final_lag"] == pytest.approx(1 - np.exp(-3 / 0.5), abs=1e-9)
    assert res.metrics["peak_src"] == 1.0
    ax = res.plot(["lag.out", "src.out"])
    lines = ax.get_lines()
    assert len(lines) == 2 and np.array_equal(lines[0].get_ydata(), res["lag.out"])
    assert np.array_equal(lines[0].get_xdata(), res.time)
    with pytest.raises(KeyError, match="not logged"):
        res.plot(["lag.nope"])
    html = res._repr_html_()
    assert "first_order" in html and "completed" in html and "final_lag" in html and "lag.out" in html


def test_vector_columns_in_the_dataframe():
    res = quadflow.simulate("diagram: v\nsolver: {method: rk4, step: 0.5, stop: 1}\nblocks:\n"
                            "  c: {type: Constant, value: [1.0, 2.0, 3.0]}\nlog: [c.out]\n")
    df = res.to_dataframe()
    assert list(df.columns) == ["c.out[0]", "c.out[1]", "c.out[2]"] and df.iloc[-1].tolist() == [1.0, 2.0, 3.0]


def test_matlab_names_are_valid_distinct_and_documented():
    labels = ["plant.position", "ctrl.pitch.pid.out", "a_b.c", "a.b_c", "time.x", "quadflow.names", "9lives.out",
              "x" * 80 + ".out", "x" * 80 + ".in"]
    names = matlab_names(labels)
    assert names[:2] == ["plant_position", "ctrl_pitch_pid_out"]
    assert len(set(names)) == len(names) and "time" not in names and "quadflow_names" not in names
    assert all(re.fullmatch(r"[A-Za-z][A-Za-z0-9_]{0,62}", n) for n in names), names
    assert names[6] == "s_9lives_out"


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    out = tmp_path_factory.mktemp("exp") / "res"
    text = ("diagram: formats\nsolver: {method: rk4, step: 0.01, stop: 2}\nblocks:\n"
            "  src: {type: Sine, frequency: 2}\n  lag: {type: TransferFunction, num: [1], den: [0.3, 1]}\n"
            "  vec: {type: Mux, inputs: 2}\nconnections: [src.out -> lag.in, src.out -> vec.in1, lag.out -> vec.in2]\n"
            "log: [src.out, lag.out, vec.out]\nmetrics:\n  - {name: lag_rms, kind: rms, signal: lag.out}\n")
    res = quadflow.simulate(text)
    written = res.save(out, formats=["npz", "csv", "mat", "parquet", "hdf5"], plots=False)
    return res, out, written


def test_mat_reads_back_with_scipy(exported):
    res, out, _ = exported
    m = scipy.io.loadmat(out / "signals.mat")
    names = {str(row[0][0]): str(row[1][0]) for row in m["quadflow_names"]}
    assert names == {"src_out": "src.out", "lag_out": "lag.out", "vec_out": "vec.out"}
    assert np.array_equal(m["time"].ravel(), res.time)
    for name, label in names.items():
        assert np.array_equal(m[name].reshape(res[label].shape), res[label])
    assert m["vec_out"].shape == (res.rows, 2)


def test_hdf5_reads_back_with_h5py(exported):
    res, out, _ = exported
    with h5py.File(out / "signals.h5", "r") as f:
        assert [str(x) for x in f.attrs["labels"]] == res.labels
        assert np.array_equal(f["time"][:], res.time)
        for label in res.labels:
            assert np.array_equal(f[label][:], res[label])


def test_parquet_reads_back_with_pyarrow(exported):
    res, out, _ = exported
    t = pq.read_table(out / "signals.parquet")
    assert t.column_names == ["time", "src.out", "lag.out", "vec.out[0]", "vec.out[1]"]
    assert np.array_equal(t["time"].to_numpy(), res.time)
    assert np.array_equal(t["vec.out[1]"].to_numpy(), res["vec.out"][:, 1])
    m = pq.read_table(out / "metrics.parquet").to_pydict()
    assert m["metric"] == ["lag_rms"] and m["value"][0] == pytest.approx(float(np.sqrt(np.mean(res["lag.out"] ** 2))))


def test_npz_and_csv_read_back(exported):
    res, out, _ = exported
    z = np.load(out / "signals.npz")
    assert sorted(z.files) == ["lag.out", "src.out", "time", "vec.out"] and np.array_equal(z["vec.out"], res["vec.out"])
    df = pd.read_csv(out / "signals.csv")
    assert list(df.columns) == ["time", "src.out", "lag.out", "vec.out[0]", "vec.out[1]"]
    assert np.array_equal(df["lag.out"].to_numpy(), res["lag.out"])          # exact: shortest round-trip text
