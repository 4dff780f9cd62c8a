"""Benchmark: one flagship-size figure (5 lines of 62,000 points: 62 s logged at 1 ms, one of them drawn as
steps) written three ways side by side in one run: quadflow's SVG writer (runner/results/svgplot.py), matplotlib's
Agg PNG (a Figure with a FigureCanvasAgg, laid out by TightLayoutEngine and saved at 110 dpi with zlib level 3,
as runner/results/plots.py writes a run's figures) and matplotlib's SVG of the same Figure.

Printed per way: the CPU time (``time.process_time``) of the first figure drawn in this process (matplotlib's
font and text caches are cold then, as in a ``quadflow run``) and the median of ``--repeat`` figures after it,
the file's size, and the ratios to the SVG writer. matplotlib's import (matplotlib.figure and the Agg backend)
is timed apart, in fresh interpreters (the median of three, bytecode cached), against the writer's import, both
after numpy's. The machine is shared: the load average is printed before and after; compare runs made at a low
load.

Run: ``python bench/bench_svgplot.py [--repeat 7] [--keep DIR]``."""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from quadflow.runner.results.svgplot import svg_figure

FILE_DPI = 110


def flagship_lines(n: int = 62_000) -> list[dict]:
    """Five signals over 62 s: smooth ones, a noisy one with spikes, a sampled one held as steps."""
    t = np.linspace(0.0, 62.0, n)
    rng = np.random.default_rng(0)
    noisy = 0.3 * np.sin(0.4 * t) + 0.05 * rng.standard_normal(n)
    noisy[[9_000, 31_000, 50_000]] = (1.5, -1.2, 1.1)
    held = np.round(4 * np.sin(0.15 * t)) / 4
    ys = [np.sin(0.3 * t) * np.exp(-t / 80), 0.8 * np.cos(0.21 * t), noisy, held, np.tanh((t - 30) / 5)]
    names = ["plant.position[0] (m)", "plant.position[1] (m)", "wind.v_wind[0] (m/s)", "ctrl.thrust_cmd (N)",
             "ref.z (m)"]
    return [{"x": t, "y": y, "label": name, "color": None, "linestyle": None, "steps": i == 3}
            for i, (y, name) in enumerate(zip(ys, names))]


def svg_writer(lines, path: Path) -> Path:
    return svg_figure(path, lines, title="flight", xlabel="time (s)", ylabel="m")


def matplotlib_figure(lines, path: Path) -> Path:
    """The figure as runner/results/plots.py draws a file's: Figure + FigureCanvasAgg, tight layout run once."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.layout_engine import TightLayoutEngine
    fig = Figure(figsize=(8, 4.5), dpi=FILE_DPI)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    for ln in lines:
        kw = {"drawstyle": "steps-post"} if ln["steps"] else {}
        ax.plot(ln["x"], ln["y"], label=ln["label"], **kw)
    ax.set_title("flight")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("m")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    TightLayoutEngine(rect=None).execute(fig)
    png = {"pil_kwargs": {"compress_level": 3}} if path.suffix == ".png" else {}
    fig.savefig(path, dpi=FILE_DPI, **png)
    return path


def cpu_times(fn, lines, path: Path, repeat: int) -> tuple[float, float, int]:
    """(first call's CPU s, median of ``repeat`` calls after it, file size in bytes). Each call writes a new file,
    as a run writes into a fresh folder (rewriting a file just written makes ext4 flush it first)."""
    times = []
    for i in range(repeat + 1):
        target = path.with_name(f"{path.stem}_{i}{path.suffix}")
        t0 = time.process_time()
        fn(lines, target)
        times.append(time.process_time() - t0)
        size = target.stat().st_size
        if i < repeat:
            target.unlink()
        else:
            target.replace(path)
    return times[0], statistics.median(times[1:]), size


def import_cpu(code: str, before: str, pycache: Path) -> float:
    """Median CPU s of ``code`` (an import) in three fresh interpreters, after ``before`` (not timed). Bytecode
    is cached under ``pycache`` (a first, untimed run writes it), as an installed package's would be."""
    prog = f"{before}\nimport time\nt0 = time.process_time()\n{code}\nprint(time.process_time() - t0)"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["PYTHONPYCACHEPREFIX"] = str(pycache)
    runs = [float(subprocess.run([sys.executable, "-c", prog], capture_output=True, text=True, check=True,
                                 env=env).stdout) for _ in range(4)]
    return statistics.median(runs[1:])


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=7, help="figures timed after the first (median)")
    ap.add_argument("--keep", type=Path, help="write the three files into this folder")
    args = ap.parse_args(argv)
    print(f"load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    lines = flagship_lines()
    print(f"figure: {len(lines)} lines of {len(lines[0]['x']):,} points, 8 x 4.5 in at {FILE_DPI} dpi")
    with tempfile.TemporaryDirectory() as tmp:
        out = args.keep or Path(tmp)
        out.mkdir(parents=True, exist_ok=True)
        rows = [("svgplot SVG", svg_writer, out / "svgplot.svg")]
        import matplotlib
        rows += [("matplotlib Agg PNG", matplotlib_figure, out / "matplotlib.png"),
                 ("matplotlib SVG", matplotlib_figure, out / "matplotlib.svg")]
        results = {name: cpu_times(fn, lines, path, args.repeat) for name, fn, path in rows}
    base_first, base_med, _ = results["svgplot SVG"]
    print(f"\n{'':20s} {'first (ms)':>11s} {'median (ms)':>12s} {'size (kB)':>10s} {'x first':>8s} {'x median':>9s}")
    for name, (first, med, size) in results.items():
        print(f"{name:20s} {first * 1e3:11.1f} {med * 1e3:12.1f} {size / 1e3:10.1f} {first / base_first:8.1f} "
              f"{med / base_med:9.1f}")
    with tempfile.TemporaryDirectory() as pycache:
        mpl = import_cpu("import matplotlib.figure, matplotlib.backends.backend_agg, matplotlib.layout_engine",
                         "import numpy", Path(pycache))
        own = import_cpu("import quadflow.runner.results.svgplot", "import numpy", Path(pycache))
    print(f"\nimport after numpy, CPU: matplotlib {mpl * 1e3:.1f} ms (version {matplotlib.__version__}), "
          f"svgplot {own * 1e3:.1f} ms")
    print(f"load average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
