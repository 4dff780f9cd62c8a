"""Benchmark: the workbench page of the flagship run in headless Chromium.

The flagship (diagrams/hybrid_flight.yaml: 62 s, 6,201 rows x 32 signals) is run into a results folder, its
page written (``quadflow.view``; the time to build it is printed), and opened from a file:// URL in headless
Chromium (the system's /usr/bin/chromium through its chromedriver, driven by selenium; the network cut off by
a proxy that goes nowhere) ``--repeat`` times, each in a fresh browser. Printed: the page's size (target:
under 5 MB) and, per load, the time from the start of navigation until the page is interactive (target:
within 2 s): the page's script has found the Bokeh document and the document is idle (BokehJS has built
every view and painted: ``Bokeh.documents[0].is_idle``), read as ``performance.now()`` in the page, and the
load event's time for comparison. With ``--study N`` a study of N runs of a small loop (each keeping its
signal) is measured the same way.

Run: ``python bench/bench_view.py [--repeat 5] [--study 40]``."""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FLIGHT = ROOT / "diagrams" / "hybrid_flight.yaml"
CHROMIUM, DRIVER = "/usr/bin/chromium", "/usr/bin/chromedriver"

LOOP = """
diagram: loop
parameters: {k: 2.0}
solver: {method: rk4, step: 0.01, stop: 5}
blocks:
  ref: {type: Step, time: 0.2, final: 1}
  err: {type: Sum, signs: "+-"}
  g: {type: Gain, gain: k}
  plant: {type: TransferFunction, num: [1], den: [0.5, 1]}
connections:
  - ref.out -> err.in1
  - plant.out -> err.in2
  - err.out -> g.in
  - g.out -> plant.in
log: [plant.out, g.out]
"""

READY = """
const d = window.Bokeh && Bokeh.documents && Bokeh.documents[0];
const nav = performance.getEntriesByType('navigation')[0];
return [document.body && document.body.dataset.ready === '1', !!(d && d.is_idle), performance.now(),
        nav ? nav.loadEventEnd : null];
"""


def browser():
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--window-size=1400,1600",
              "--proxy-server=127.0.0.1:9", "--proxy-bypass-list=<-loopback>", "--no-first-run"):
        opts.add_argument(a)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(service=Service(DRIVER), options=opts)


def interactive(page: Path) -> tuple[float, float, list]:
    """(ms until interactive, ms until the load event, the console's errors) of one load in a fresh browser."""
    driver = browser()
    try:
        driver.get(page.resolve().as_uri())
        deadline = time.monotonic() + 60
        while True:
            ready, idle, now, load = driver.execute_script(READY)
            if ready and idle:
                break
            if time.monotonic() > deadline:
                raise SystemExit(f"{page}: not interactive within 60 s")
            time.sleep(0.01)
        errors = [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]
        return now, load or float("nan"), errors
    finally:
        driver.quit()


def measure(what: str, page: Path, repeat: int) -> None:
    size = page.stat().st_size
    times, loads = [], []
    for _ in range(repeat):
        t, load, errors = interactive(page)
        if errors:
            print(f"  console errors: {errors}")
        times.append(t)
        loads.append(load)
    print(f"{what}: page {size / 1e6:.2f} MB (target < 5 MB: {'ok' if size < 5e6 else 'OVER'}); interactive "
          f"after {statistics.median(times) / 1000:.2f} s median (min {min(times) / 1000:.2f}, max "
          f"{max(times) / 1000:.2f}; target < 2 s: {'ok' if statistics.median(times) < 2000 else 'OVER'}), "
          f"load event at {statistics.median(loads) / 1000:.2f} s, over {repeat} loads")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--study", type=int, default=0, metavar="N", help="also a study page of N runs")
    args = ap.parse_args(argv)
    if not (Path(CHROMIUM).is_file() and Path(DRIVER).is_file()):
        print(f"no {CHROMIUM} and {DRIVER} (Debian: apt-get install chromium chromium-driver)", file=sys.stderr)
        return 2
    import quadflow
    print(f"load {os.getloadavg()[0]:.2f} (the machine may be shared)")
    with tempfile.TemporaryDirectory(prefix="bench-view-") as tmp:
        tmp = Path(tmp)
        res = quadflow.simulate(FLIGHT, out=tmp / "flight", plots=False, formats=[])
        print(f"flagship: {res.rows:,} rows x {len(res.labels)} signals")
        t0 = time.perf_counter()
        page = quadflow.view(tmp / "flight", tmp / "flight.html")
        print(f"flagship page built in {time.perf_counter() - t0:.2f} s")
        measure("flagship", page, args.repeat)
        if args.study:
            (tmp / "loop.yaml").write_text(LOOP)
            ks = [round(0.5 + 0.25 * i, 2) for i in range(args.study)]
            spec = tmp / "s.yaml"
            spec.write_text(f"diagram: {tmp / 'loop.yaml'}\nfactors: {{k: {ks}}}\nkeep: [plant.out]\n")
            quadflow.study(spec, tmp / "study", workers=1, executor="serial", plots=False)
            t0 = time.perf_counter()
            page = quadflow.view(tmp / "study", tmp / "study.html")
            print(f"{args.study}-run study page built in {time.perf_counter() - t0:.2f} s")
            measure(f"{args.study}-run study", page, args.repeat)
    print(f"load {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
