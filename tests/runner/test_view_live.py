"""The workbench page while a run or a study goes (runner/view/live.py): written before the first row, rewritten
with the rows that reached the store (a reload shows them), saying it is in progress and when it was written;
the final page is the finished folder's; the page lies beside the results folder, which a later run still
replaces."""
from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import numpy as np
import pandas as pd

import quadflow
from quadflow.runner.cli import main
from quadflow.runner.results.store import HDF5Store
from quadflow.runner.view.live import LivePage, run_snapshot

_spec = importlib.util.spec_from_file_location("view_cases", Path(__file__).with_name("test_view.py"))
cases = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(cases)             # the diagrams and the page reader of test_view.py
Page = cases.Page


def _loop(write) -> Path:
    write("ctrl.yaml", cases.CTRL)
    return write("loop.yaml", cases.TOP)


def test_a_run_page_shows_the_rows_that_reached_the_store(write, tmp_path):
    plan = quadflow.compile(_loop(write))
    h5 = tmp_path / "staging" / "signals.h5"
    h5.parent.mkdir()
    page = tmp_path / "live.html"
    live = LivePage(page, run_snapshot(plan, h5, "live run"), interval=3600).start()   # rewritten by hand here
    first = Page(page.read_text())
    assert first.find(id="qf-live") and first.manifest()["runs"][0]["rows"] == 0
    store = HDF5Store(h5, ["plant.out"], [()], chunk_rows=100)
    t = np.arange(250) * 0.01
    store.append(t, [np.sin(t)])                # two whole chunks reach the file, 50 rows wait in memory
    live.write_now()
    html = page.read_text()
    seen = Page(html)
    assert seen.manifest()["runs"][0]["rows"] == 200
    assert "In progress" in html and "200 rows written" in html and "t = 1.99 of 2 s" in html
    assert re.search(r'id="qf-written">\d{4}-\d\d-\d\d \d\d:\d\d:\d\d', html)
    se = next(s for s in seen.manifest()["signals"] if s["label"] == "plant.out")["series"][0]
    drawn = cases.sources_by_name(seen.bokeh())[se["source"]]
    np.testing.assert_allclose(drawn[se["y"]], np.sin(t[:200]), rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(drawn[se["x"]], t[:200])
    store.append(t[-1] + 0.01 + np.arange(100) * 0.01, [np.zeros(100)])
    live.write_now()
    assert Page(page.read_text()).manifest()["runs"][0]["rows"] == 300
    store.close()
    live.record = live.snapshot.record
    live.record["status"] = "completed"
    live.finish()
    final = Page(page.read_text())
    assert not final.find(id="qf-live") and final.manifest()["live"] is None
    assert final.manifest()["runs"][0]["rows"] == 350
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".live.html")] == []   # no temporary left


def test_run_view_writes_the_page_beside_the_folder_which_a_later_run_replaces(write, tmp_path, monkeypatch,
                                                                               capsys):
    loop = _loop(write)
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(loop), "--out", "res", "--view", "--no-plot"]) == 0
    err = capsys.readouterr().err
    assert "page: " in err and str(tmp_path / "res.html") in err
    html = (tmp_path / "res.html").read_text()
    page = Page(html)
    assert "In progress" not in html and page.manifest()["live"] is None
    import h5py
    with h5py.File(tmp_path / "res" / "signals.h5", "r") as f:
        logged = [str(x) for x in f.attrs["labels"]]
    listed = [a["data-signal"] for a in page.find("li") if "qf-sig" in a.get("class", "").split()]
    assert len(logged) == 5 and sorted(listed) == sorted(logged)
    assert page.manifest()["runs"][0]["status"] == "completed"
    assert not any(p.suffix == ".html" for p in (tmp_path / "res").iterdir())
    assert main(["run", str(loop), "--out", "res", "--set", "k=6", "--view", "--no-plot"]) == 0   # replaced
    import json
    assert json.loads((tmp_path / "res" / "run.json").read_text())["parameters"]["k"] == 6


def test_a_run_without_out_gets_its_page_here_and_a_failed_run_says_so(write, tmp_path, monkeypatch, capsys):
    loop = _loop(write)
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(loop), "--view", "live.html", "--no-plot"]) == 0
    page = Page((tmp_path / "live.html").read_text())
    assert page.manifest()["runs"][0]["rows"] == 201 and page.manifest()["live"] is None
    bad = write("boom.yaml", """
        diagram: boom
        solver: {method: rk4, step: 0.01, stop: 100}
        blocks:
          x: {type: Integrator, initial: 1}
          g: {type: Gain, gain: 200}
        connections: [x.out -> g.in, g.out -> x.in]
        log: [x.out]
        """)
    assert main(["run", str(bad), "--out", "bad", "--view", "--no-plot"]) != 0
    html = (tmp_path / "bad.html").read_text()
    assert "the run is failed" in html and "NaN or infinite" in html


def test_study_view_writes_the_study_page_beside_its_folder(write, tmp_path, monkeypatch, capsys):
    loop = _loop(write)
    monkeypatch.chdir(tmp_path)
    spec = write("s.yaml", f"diagram: {loop}\nfactors: {{k: [1, 2, 4]}}\nkeep: [plant.out]\n")
    assert main(["study", str(spec), "--out", "st", "--view", "--workers", "1", "--no-progress"]) == 0
    assert str(tmp_path / "st.html") in capsys.readouterr().err
    html = (tmp_path / "st.html").read_text()
    page = Page(html)
    table = pd.read_parquet(tmp_path / "st" / "results.parquet")
    body = [a for a, _cells in page.rows if "data-run" in a]
    assert sorted(int(a["data-run"]) for a in body) == sorted(table["run_id"].tolist())
    assert page.manifest()["live"] is None and "In progress" not in html
    assert not any(p.suffix == ".html" for p in (tmp_path / "st").iterdir())
    assert main(["study", str(spec), "--out", "st", "--overwrite", "--view", "--workers", "1",
                 "--no-progress"]) == 0
