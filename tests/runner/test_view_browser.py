"""The workbench page in a real browser: headless Chromium (the system's, driven by selenium through the system's
chromedriver; nothing is downloaded) opens the flagship's page and a comparison from file:// URLs with the
network cut off (a proxy that goes nowhere), and the DOM and the console say: no script error, the plots
rendered, every logged signal listed, clicking the ``ctrl`` subsystem shows its blocks, clicking a wire adds a
plot, cursors read out, two runs in two colours with both names, a study row opens its run, a 40-run study
filters, sorts and opens a run, a page written while its run goes says so and plots the rows written so far.
Screenshots of each state are kept in the test's temporary folder. Skipped, saying why, where there is no
chromium."""
from __future__ import annotations

import shutil
import time
from pathlib import Path

import pytest

import quadflow

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = next((p for p in ("/usr/bin/chromium", "/usr/bin/chromium-browser", shutil.which("chromium") or "")
                 if p and Path(p).is_file()), None)
DRIVER = next((p for p in ("/usr/bin/chromedriver", shutil.which("chromedriver") or "") if p and Path(p).is_file()),
              None)

pytestmark = [
    pytest.mark.skipif(CHROMIUM is None or DRIVER is None,
                       reason="no chromium and chromedriver on this machine (Debian: apt-get install chromium "
                              "chromium-driver); the page's content is checked without a browser in test_view.py"),
]


@pytest.fixture(scope="module")
def browser():
    webdriver = pytest.importorskip("selenium.webdriver", reason="selenium is not installed (the test extra has it)")
    from selenium.webdriver.chrome.service import Service
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--window-size=1400,1600",
              "--proxy-server=127.0.0.1:9", "--proxy-bypass-list=<-loopback>", "--no-first-run"):
        opts.add_argument(a)                     # the proxy goes nowhere: the page must need no network
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(DRIVER), options=opts)
    yield driver
    driver.quit()


def _open(driver, page: Path) -> float:
    t0 = time.perf_counter()
    driver.get(page.resolve().as_uri())
    for _ in range(300):
        if driver.execute_script("return document.body && document.body.dataset.ready === '1'"):
            break
        time.sleep(0.05)
    else:
        raise AssertionError("the page's script never found the Bokeh document")
    time.sleep(0.5)                                 # Bokeh lays out and paints after the document is ready
    return time.perf_counter() - t0


def _errors(driver) -> list[dict]:
    return [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]


ROOT_VIEWS = """
const v = Object.values(Bokeh.index).find(v => v.model.name === arguments[0]);
if (!v) { return null; }
return v.child_views.filter(c => c.model.visible).map(c => [c.model.name, c.el.getBoundingClientRect().height]);
"""


def test_the_flagship_page_in_a_browser(browser, tmp_path):
    out = tmp_path / "flight"
    res = quadflow.simulate(ROOT / "diagrams" / "hybrid_flight.yaml", out=out, plots=False, formats=[])
    page = quadflow.view(out, tmp_path / "flight.html")
    assert page.stat().st_size < 5e6
    _open(browser, page)          # loaded and laid out; how long it takes is bench/bench_view.py's to time
    assert _errors(browser) == []
    shown = browser.execute_script(ROOT_VIEWS, "qf-plots")
    assert shown and all(h > 100 for _name, h in shown), shown         # the visible plots were laid out
    listed = browser.execute_script(
        "return Array.from(document.querySelectorAll('li.qf-sig')).map(e => e.dataset.signal)")
    assert sorted(listed) == sorted(res.labels)
    browser.save_screenshot(str(tmp_path / "1-opened.png"))
    # the ctrl subsystem opens its level
    browser.execute_script("document.querySelector('rect[data-open=\"ctrl\"]').dispatchEvent(new MouseEvent('click'))")
    assert browser.execute_script("return document.body.dataset.level") == "ctrl"
    blocks = browser.execute_script(
        "return Array.from(document.querySelectorAll('.qf-level:not([hidden]) rect.qf-block'))"
        ".map(e => e.dataset.block)")
    assert "ctrl.frame" in blocks and all(b.startswith("ctrl.") for b in blocks)
    crumbs = browser.execute_script("return document.getElementById('qf-crumbs').textContent")
    assert crumbs.startswith("hybrid_flight") and crumbs.endswith("ctrl")
    browser.save_screenshot(str(tmp_path / "2-ctrl.png"))
    # a logged wire not plotted yet: a click adds its plot
    hidden = browser.execute_script(
        "const names = Object.values(Bokeh.index)[0].child_views.filter(c => c.model.visible).map(c => c.model.name);"
        "const w = Array.from(document.querySelectorAll('.qf-level:not([hidden]) g.qf-wire.logged'))"
        ".find(g => !names.includes('sig:' + g.dataset.signal));"
        "w.dispatchEvent(new MouseEvent('click')); return w.dataset.signal;")
    time.sleep(0.5)
    now = [n for n, _h in browser.execute_script(ROOT_VIEWS, "qf-plots")]
    assert now[0] == f"sig:{hidden}" and len(now) == len(shown) + 1
    # two cursors and their difference
    browser.execute_script("window.qfTap(10); window.qfTap(20);")
    read = browser.execute_script("return document.getElementById('qf-cur-read').textContent")
    assert "t1 = 10 s" in read and "\u0394t = 10 s" in read
    assert browser.execute_script("return document.querySelectorAll('#qf-readout tr').length") > 2
    browser.save_screenshot(str(tmp_path / "3-wire-and-cursors.png"))
    assert _errors(browser) == []


def test_two_runs_and_a_study_in_a_browser(browser, tmp_path, write):
    import importlib.util
    spec = importlib.util.spec_from_file_location("view_cases", Path(__file__).with_name("test_view.py"))
    cases = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(cases)                  # the diagrams of test_view.py
    write("ctrl.yaml", cases.CTRL)
    loop = write("loop.yaml", cases.TOP)
    a, b = tmp_path / "slow", tmp_path / "fast"
    quadflow.simulate(loop, out=a, plots=False)
    quadflow.simulate(loop, {"k": "6"}, out=b, plots=False)
    _open(browser, quadflow.view([a, b], tmp_path / "two.html"))
    assert _errors(browser) == []
    colours = browser.execute_script(
        "const doc = Bokeh.documents[0]; const out = {};"
        "for (const m of doc.all_models) { if (m.name && m.name.startsWith('r:') && m.glyph) {"
        "  out[m.name.split(':')[1]] = m.glyph.line_color; } } return out;")
    assert set(colours) == {"0", "1"} and colours["0"] != colours["1"]
    legend = browser.execute_script(
        "const doc = Bokeh.documents[0]; const out = [];"
        "for (const m of doc.all_models) { if (m.type === 'LegendItem' || (m.label && m.renderers)) {"
        "  out.push(m.label.value); } } return out;")
    assert any(s.startswith("slow: plant.out") for s in legend) and any(s.startswith("fast: plant.out") for s in legend)
    browser.save_screenshot(str(tmp_path / "4-two-runs.png"))
    spec = write("s.yaml", f"diagram: {loop}\nfactors: {{k: [1, 2, 4, 8]}}\nkeep: [plant.out]\n")
    quadflow.study(spec, tmp_path / "study", workers=1)
    _open(browser, quadflow.view(tmp_path / "study", tmp_path / "study.html"))
    assert _errors(browser) == []
    assert browser.execute_script(ROOT_VIEWS, "qf-plots") == []        # no run opened yet
    browser.execute_script("document.querySelector('#qf-study-table tr[data-run=\"2\"]').click()")
    time.sleep(0.5)
    shown = browser.execute_script(ROOT_VIEWS, "qf-plots")
    assert [n for n, _h in shown] == ["sig:plant.out"] and shown[0][1] > 100
    visible = browser.execute_script(
        "const doc = Bokeh.documents[0]; const out = [];"
        "for (const m of doc.all_models) { if (m.name && m.name.startsWith('r:') && m.visible) { out.push(m.name); } }"
        "return out;")
    assert visible == ["r:2:plant.out:0"]
    grid = browser.execute_script(
        "const v = Object.values(Bokeh.index).find(v => v.model.name === 'qf-study-plots'); return !!v;")
    assert grid
    browser.save_screenshot(str(tmp_path / "5-study-row.png"))
    assert _errors(browser) == []


def test_a_forty_run_study_in_a_browser(browser, tmp_path, write):
    import importlib.util
    spec = importlib.util.spec_from_file_location("view_cases", Path(__file__).with_name("test_view.py"))
    cases = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(cases)
    write("ctrl.yaml", cases.CTRL)
    loop = write("loop.yaml", cases.TOP)
    ks = [0.25 * (i + 1) for i in range(40)]
    study = write("s40.yaml", f"diagram: {loop}\nfactors: {{k: {ks}}}\nkeep: [plant.out]\n")
    quadflow.study(study, tmp_path / "study40", workers=1, executor="serial")
    page = quadflow.view(tmp_path / "study40", tmp_path / "study40.html")
    assert page.stat().st_size < 5e6
    _open(browser, page)
    assert _errors(browser) == []
    rows = browser.execute_script("return Array.from(document.querySelectorAll('#qf-study-table tbody tr'))"
                                  ".map(r => [r.dataset.run, r.classList.contains('qf-has-signals')])")
    assert len(rows) == 40 and all(has for _run, has in rows)
    # filter by a term on the factor, then sort by it
    browser.execute_script("const f = document.getElementById('qf-filter'); f.value = 'k>=5';"
                           "f.dispatchEvent(new Event('input'));")
    shown = browser.execute_script("return Array.from(document.querySelectorAll('#qf-study-table tbody tr'))"
                                   ".filter(r => !r.hidden).length")
    assert shown == sum(k >= 5 for k in ks)
    assert browser.execute_script("return document.getElementById('qf-count').textContent") == \
        f"{shown} of 40 runs"
    col = browser.execute_script("return Array.from(document.querySelectorAll('#qf-study-table thead th'))"
                                 ".findIndex(th => th.dataset.col === 'k')")
    for _ in range(2):                               # twice: descending
        browser.execute_script(f"document.querySelectorAll('#qf-study-table thead th')[{col}].click()")
    first = browser.execute_script(f"return document.querySelector('#qf-study-table tbody tr').cells[{col}]"
                                   ".dataset.v")
    assert float(first) == max(ks)
    browser.save_screenshot(str(tmp_path / "6-study-40-filtered.png"))
    browser.execute_script("const f = document.getElementById('qf-filter'); f.value = '';"
                           "f.dispatchEvent(new Event('input'));")
    run = rows[17][0]
    browser.execute_script(f"document.querySelector('#qf-study-table tr[data-run=\"{run}\"]').click()")
    time.sleep(0.5)
    visible = browser.execute_script(
        "const doc = Bokeh.documents[0]; const out = [];"
        "for (const m of doc.all_models) { if (m.name && m.name.startsWith('r:') && m.visible) { out.push(m.name); } }"
        "return out;")
    assert visible == [f"r:{run}:plant.out:0"]
    shown = browser.execute_script(ROOT_VIEWS, "qf-plots")
    assert [n for n, _h in shown] == ["sig:plant.out"] and shown[0][1] > 100
    browser.save_screenshot(str(tmp_path / "7-study-40-run.png"))
    assert _errors(browser) == []


def test_a_page_in_progress_in_a_browser(browser, tmp_path, write):
    import importlib.util

    import numpy as np

    from quadflow.runner.results.store import HDF5Store
    from quadflow.runner.view.live import LivePage, run_snapshot
    spec = importlib.util.spec_from_file_location("view_cases", Path(__file__).with_name("test_view.py"))
    cases = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(cases)
    write("ctrl.yaml", cases.CTRL)
    plan = quadflow.compile(write("loop.yaml", cases.TOP))
    h5 = tmp_path / "signals.h5"
    store = HDF5Store(h5, ["plant.out"], [()], chunk_rows=50)
    t = np.arange(120) * 0.01
    store.append(t, [1 - np.exp(-t)])
    page = tmp_path / "live.html"
    live = LivePage(page, run_snapshot(plan, h5, "live"), interval=3600).start()
    _open(browser, page)
    assert _errors(browser) == []
    banner = browser.execute_script("return document.getElementById('qf-live').textContent")
    assert "the run is in progress: 100 rows written" in banner
    assert browser.execute_script("return document.getElementById('qf-autoreload').checked") is True
    shown = browser.execute_script(ROOT_VIEWS, "qf-plots")
    assert [n for n, _h in shown] == ["sig:plant.out"] and shown[0][1] > 100
    browser.save_screenshot(str(tmp_path / "8-in-progress.png"))
    store.close()
    live.stop()
