"""The workbench page (quadflow view), read back with an HTML parser and the page's Bokeh document: every logged
signal by its logged name and unit, runs overlaid in distinct colours with their names, a spike kept by the
display's downsampling, a study's table equal to results.parquet, a subsystem's drawing present and linked;
the bad inputs; and the plot fixes (legends by logged names, the matplotlib backend left alone)."""
from __future__ import annotations

import base64
import gzip
import json
from html.parser import HTMLParser

import numpy as np
import pandas as pd
import pytest

import quadflow
from quadflow.runner.cli import main
from quadflow.runner.view.downsample import envelope
from quadflow.runner.view.page import build
from quadflow.runner.view.sources import Run, Sources

CTRL = """
diagram: ctrl
parameters: {k: 1.0}
inports: [e]
outports: [u, mode]
blocks:
  gain: {type: Gain, gain: k}
  hold: {type: ZeroOrderHold, sample_time: 0.1}
  cmp: {type: CompareToConstant, operator: ">", constant: 0.5}
connections:
  - in.e -> gain.in
  - gain.out -> hold.in
  - hold.out -> cmp.in, out.u
  - cmp.out -> out.mode
log: [gain.out]
"""

TOP = """
diagram: loop
parameters: {k: 2.0}
solver: {method: rk4, step: 0.01, stop: 2}
blocks:
  ref: {type: Step, time: 0.2, final: 1}
  err: {type: Sum, signs: "+-"}
  controller: {type: ctrl.yaml, k: k}
  plant: {type: TransferFunction, num: [1], den: [0.5, 1]}
  vec: {type: Mux, inputs: 2}
connections:
  - ref.out -> err.in1
  - plant.out -> err.in2
  - err.out -> controller.e
  - controller.u -> plant.in
  - plant.out -> vec.in1
  - ref.out -> vec.in2
log: [plant.out, controller.u, controller.mode, vec.out]
"""


class Page(HTMLParser):
    """Elements with their attributes (and the text of scripts) of a page."""

    def __init__(self, html: str):
        super().__init__()
        self.elements: list[tuple[str, dict]] = []
        self.scripts: list[tuple[dict, str]] = []
        self._script: dict | None = None
        self._row: list | None = None
        self.rows: list[tuple[dict, list[dict]]] = []
        self.feed(html)

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.elements.append((tag, a))
        if tag == "script":
            self._script = a
            self._text = []
        if tag == "tr":
            self._row = []
            self.rows.append((a, self._row))
        if tag == "td" and self._row is not None:
            self._row.append(a)

    def handle_data(self, data):
        if self._script is not None:
            self._text.append(data)

    def handle_endtag(self, tag):
        if tag == "script" and self._script is not None:
            self.scripts.append((self._script, "".join(self._text)))
            self._script = None

    def find(self, tag=None, **attrs):
        return [a for t, a in self.elements if (tag is None or t == tag)
                and all(a.get(k.replace("_", "-")) == v for k, v in attrs.items())]

    def manifest(self) -> dict:
        return json.loads(next(text for a, text in self.scripts if a.get("id") == "qf-manifest"))

    def bokeh(self) -> list[dict]:
        """Every object of the page's Bokeh document, with ``data`` decoded for ColumnDataSources."""
        text = next(text for a, text in self.scripts if a.get("type") == "application/json"
                    and a.get("id") != "qf-manifest")
        docs = json.loads(text)
        found: list[dict] = []

        def walk(v):
            if isinstance(v, dict):
                if v.get("type") == "object" and "name" in v:
                    found.append(v)
                for w in v.values():
                    walk(w)
            elif isinstance(v, list):
                for w in v:
                    walk(w)

        walk(docs)
        return found


def ndarray(v) -> np.ndarray:
    """A Bokeh-serialised array (base64, gzip'ed or not) as numpy."""
    if isinstance(v, list):
        return np.asarray(v, dtype=float)
    raw = base64.b64decode(v["array"]["data"])
    if raw[:2] == b"\x1f\x8b":
        raw = gzip.decompress(raw)
    return np.frombuffer(raw, dtype=v["dtype"])


def sources_by_name(objs) -> dict[str, dict[str, np.ndarray]]:
    out = {}
    for o in objs:
        at = o.get("attributes", {})
        if o["name"] == "ColumnDataSource" and "data" in at and at.get("name"):
            out[at["name"]] = {k: ndarray(v) for k, v in at["data"]["entries"]}
    return out


@pytest.fixture
def loop(write):
    write("ctrl.yaml", CTRL)
    return write("loop.yaml", TOP)


@pytest.fixture
def run_folder(loop, tmp_path):
    out = tmp_path / "run_a"
    res = quadflow.simulate(loop, out=out, plots=False)
    return out, res


def page_of(paths, tmp_path, name="page.html") -> tuple[Page, str]:
    out = quadflow.view(paths, tmp_path / name)
    html = out.read_text()
    return Page(html), html


def test_every_logged_signal_is_listed_by_its_logged_name_and_unit(run_folder, tmp_path):
    folder, res = run_folder
    page, html = page_of(folder, tmp_path)
    listed = {a["data-signal"]: a.get("data-unit", "") for a in page.find("li") if "qf-sig" in a.get("class", "")}
    assert set(listed) == set(res.labels)
    from quadflow.runner.results.plots import _Sources
    src = _Sources(res.plan)
    assert listed == {lab: src.unit(lab) for lab in res.labels}
    objs = page.bokeh()
    figures = {o["attributes"].get("name") for o in objs if o["name"] == "Figure"}
    assert {f"sig:{lab}" for lab in res.labels} <= figures
    m = page.manifest()
    vec = next(s for s in m["signals"] if s["label"] == "vec.out")
    assert vec["elements"] == ["vec.out[0]", "vec.out[1]"] and len(vec["series"]) == 2
    mode = next(s for s in m["signals"] if s["label"] == "controller.mode")
    assert mode["discrete"]                                     # drawn as steps
    steps = [o for o in objs if o["name"] == "Step"]
    assert steps
    # a one-sample check of the data: the plotted plant.out is the logged one
    data = sources_by_name(objs)
    se = next(s for s in m["signals"] if s["label"] == "plant.out")["series"][0]
    np.testing.assert_allclose(data[se["source"]][se["y"]], res["plant.out"], rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(data[se["source"]][se["x"]], res.time)
    assert "<script src=" not in html and "<link" not in html       # every script and style inline


def test_two_runs_have_distinct_colours_and_their_names_in_the_legend(loop, tmp_path):
    a = tmp_path / "gain2"
    b = tmp_path / "gain5"
    quadflow.simulate(loop, out=a, plots=False)
    quadflow.simulate(loop, {"k": "5"}, out=b, plots=False)
    page, _ = page_of([a, b], tmp_path)
    objs = page.bokeh()
    renderers = [o["attributes"] for o in objs if o["name"] == "GlyphRenderer"
                 and str(o["attributes"].get("name", "")).startswith("r:")]
    colour = {}
    for r in renderers:
        run = r["name"].split(":")[1]
        colour.setdefault(run, set()).add(r["glyph"]["attributes"]["line_color"])
    assert set(colour) == {"0", "1"} and not colour["0"] & colour["1"]
    labels = [o["attributes"]["label"]["value"] for o in objs if o["name"] == "LegendItem"]
    assert any(lab.startswith("gain2: plant.out") for lab in labels)
    assert any(lab.startswith("gain5: plant.out") for lab in labels)
    assert any("gain5 minus gain2" in lab for lab in labels)           # the difference plot
    figures = {o["attributes"].get("name") for o in objs if o["name"] == "Figure"}
    assert "diff:plant.out" in figures
    # the record diff names the parameter that differs, the metrics table is there
    differs = [a["data-key"] for a in page.find("tr") if a.get("class") == "qf-differs"]
    assert "parameters.k" in differs and "sha256" not in differs


def test_a_one_sample_spike_survives_the_display_downsampling(tmp_path):
    n = 1_000_000
    t = np.arange(n) * 1e-3
    y = np.sin(t)
    y[654_321] = 42.0
    y[123_457] = -17.0
    tt, yy = envelope(t, y, 2000)
    assert len(tt) <= 2000 and yy.max() == 42.0 and yy.min() == -17.0
    assert tt[np.argmax(yy)] == t[654_321]
    run = Run("long", None, {"status": "completed"}, {}, t, {"probe.out": y})
    page = Page(build(Sources(runs=[run])))
    m = page.manifest()
    se = m["signals"][0]["series"][0]
    data = sources_by_name(page.bokeh())[se["source"]]
    assert len(data[se["y"]]) <= m["max_points"] < n
    assert data[se["y"]].max() == np.float32(42.0) and data[se["y"]].min() == np.float32(-17.0)
    assert m["thinned"] == [{"signal": "probe.out (long)", "samples": n, "drawn": len(data["t"])}]
    assert page.find(id="qf-thinned")                                   # said on the page


def test_the_study_table_equals_results_parquet_and_rows_open_their_runs(loop, write, tmp_path):
    spec = write("s.yaml", f"diagram: {loop}\nfactors: {{k: [1, 2, 4], 'controller.k': [1, 3]}}\n"
                 "keep: [plant.out]\n")
    out = tmp_path / "study"
    quadflow.study(spec, out, workers=1)
    table = pd.read_parquet(out / "results.parquet")
    page, _ = page_of(out, tmp_path)
    rows = [(a, cells) for a, cells in page.rows if "data-run" in a]
    assert [int(a["data-run"]) for a, _ in rows] == list(table["run_id"])
    heads = [a["data-col"] for a in page.find("th") if "data-col" in a]
    assert heads == [c for c in table.columns if c != "signals"]
    for (a, cells), rec in zip(rows, table.to_dict("records")):
        for head, cell in zip(heads, cells):
            v = rec[head]
            if isinstance(v, (int, float, np.number)) and not isinstance(v, bool):
                assert float(cell["data-v"]) == pytest.approx(float(v), rel=1e-5)
            else:
                assert cell["data-v"] == str(v)
        assert ("qf-has-signals" in a.get("class", "")) == bool(rec["signals"])
    m = page.manifest()
    assert m["study"]["rows"] == len(table) and m["study"]["factors"] == ["k", "controller.k"]
    se = next(s for s in m["signals"] if s["label"] == "plant.out")["series"]
    assert sorted(int(s["run"]) for s in se) == sorted(table["run_id"])  # each row's run has its renderer
    figures = {o["attributes"].get("name") for o in page.bokeh() if o["name"] == "Figure"}
    first = m["study"]["metrics"][0]
    assert {f"scatter:{first}:k", f"box:{first}:k", f"box:{first}:controller.k", f"heatmap:{first}"} <= figures


def test_a_subsystems_drawing_is_present_and_linked(run_folder, tmp_path):
    folder, res = run_folder
    page, _ = page_of(folder, tmp_path)
    levels = {a["data-path"] for a in page.find("div") if a.get("class") == "qf-level"}
    assert levels == {"", "controller"}
    opens = [a for a in page.find("rect") if a.get("data-open")]
    assert [a["data-open"] for a in opens] == ["controller"]
    blocks = {a["data-block"] for a in page.find("rect") if a.get("class") == "qf-block"}
    assert {"controller.gain", "controller.hold", "controller.cmp", "plant", "ref"} <= blocks
    info = page.manifest()["blocks"]
    assert info["controller.gain"]["type"] == "Gain" and info["controller.gain"]["where"].endswith("ctrl.yaml:6")
    assert info["controller"]["kind"] == "subsystem"
    wires = {a["data-signal"] for a in page.find("g") if "qf-wire" in a.get("class", "")}
    assert {"plant.out", "controller.u", "controller.gain.out"} <= wires


def test_a_diagram_alone_and_the_bad_inputs(loop, tmp_path, capsys):
    out = quadflow.view(loop, tmp_path / "d.html")
    page = Page(out.read_text())
    assert page.find("div", data_path="controller") and not page.find("li", data_signal="plant.out")
    assert main(["view", str(tmp_path / "nope")]) == 2
    assert f"{tmp_path / 'nope'}: no such file or folder" in capsys.readouterr().err
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    assert main(["view", str(tmp_path / "other")]) == 2
    assert "not a results folder" in capsys.readouterr().err
    assert main(["view", str(loop), "--out", str(tmp_path / "x.png")]) == 2


def test_a_truncated_signals_file_and_a_failed_run_give_a_page_that_says_so(run_folder, tmp_path):
    folder, _ = run_folder
    h5 = folder / "signals.h5"
    h5.write_bytes(h5.read_bytes()[:2000])
    rec = json.loads((folder / "run.json").read_text())
    rec.update(status="failed", error="a made-up failure", stopped_at=1.25)
    (folder / "run.json").write_text(json.dumps(rec))
    page, html = page_of(folder, tmp_path)
    notes = " ".join(page.manifest()["notes"])
    assert "signals.h5 cannot be read" in notes and "the run is failed, stopped at t = 1.25 s" in notes
    assert "a made-up failure" in html and page.find("div", data_path="controller")


def test_the_cli_writes_the_page_beside_the_folder(run_folder, capsys):
    folder, _ = run_folder
    assert main(["view", str(folder)]) == 0
    page = folder.parent / "run_a.html"
    assert page.is_file() and str(page) in capsys.readouterr().out
    assert sorted(p.name for p in folder.iterdir()) == sorted(json.loads((folder / "run.json").read_text())
                                                               ["outputs"])


# ------------------------------------------------------------------------------------------------ the plot fixes
def test_legends_use_the_logged_names_and_overlays_get_colours_and_run_names(loop):
    import matplotlib.pyplot as plt
    a = quadflow.simulate(loop)
    b = quadflow.simulate(loop, {"k": "5"})
    ax = a.plot(["vec.out"])
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["vec.out[0]", "vec.out[1]"]
    fig, ax = plt.subplots()
    a.plot("plant.out", ax=ax, name="k=2")
    b.plot("plant.out", ax=ax, name="k=5")
    lines = ax.get_lines()
    assert [ln.get_label() for ln in lines] == ["k=2: plant.out", "k=5: plant.out"]
    assert lines[0].get_color() != lines[1].get_color()
    plt.close("all")


def test_plots_never_switch_the_users_backend(loop, tmp_path):
    import matplotlib
    import matplotlib.pyplot as plt
    from quadflow.runner.results.plots import draw_plots
    before = matplotlib.get_backend()
    plt.switch_backend("svg")                    # a backend the user chose (not Agg)
    try:
        res = quadflow.simulate(loop.parent / "loop.yaml")
        res.plot("plant.out")
        text = TOP + "plots:\n  - {title: Out, signals: [plant.out], file: out.png}\n"
        res2 = quadflow.simulate(text, base=loop.parent)
        draw_plots(res2, tmp_path)
        assert (tmp_path / "out.png").read_bytes()[:4] == b"\x89PNG"
        assert matplotlib.get_backend() == "svg"
        assert len(plt.get_fignums()) == 1       # the Results.plot figure is the user's; the file's is not in pyplot
    finally:
        plt.close("all")
        plt.switch_backend(before)


def test_a_study_with_no_finished_run_gives_a_page_that_says_so(loop, write, tmp_path):
    spec = write("s.yaml", f"diagram: {loop}\nfactors: {{k: [1, 2]}}\n")
    out = tmp_path / "study"
    quadflow.study(spec, out, workers=1)
    (out / "results.parquet").unlink()
    page, html = page_of(out, tmp_path)
    assert "the study has no finished run yet" in " ".join(page.manifest()["notes"])
    assert page.manifest()["study"]["rows"] == 0 and page.find("div", data_path="controller")


def test_the_page_stays_bounded_however_long_the_signals(tmp_path):
    from quadflow.runner.view.page import DATA_BUDGET
    n = 400_000
    t = np.arange(n) * 1e-3
    rng = np.random.default_rng(1)
    runs = [Run(f"run{k}", None, {"status": "completed"}, {}, t,
                {f"s{j}.out": rng.standard_normal((n, 3)) for j in range(6)}) for k in range(2)]
    html = build(Sources(runs=runs))
    page = Page(html)
    m = page.manifest()
    data = sources_by_name(page.bokeh())
    drawn = sum(v.nbytes for cols in data.values() for v in cols.values())
    assert drawn <= DATA_BUDGET and m["max_points"] < n
    assert len(m["thinned"]) == 2 * 6 + 6            # every series of both runs and the differences
    assert len(html) < DATA_BUDGET * 1.4 + 2_000_000
