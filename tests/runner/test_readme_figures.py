"""Every measured figure in the README (a wall time, a speed, a rate of runs) has the command that measures it
beside it: in the same paragraph or table row, in the paragraph introducing its table, or in the code block just
before it. ``python bench/readme_figures.py`` measures them all; this test fails on a figure copied by hand
without its command, and on README or docs text that speaks of issues instead of the product."""
from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

# words that make a number a measurement of this machine's speed, not a simulated quantity
MEASURED = re.compile(r"wall time|real time|runs/min|us/step|us per|us/evaluation|\btook \d|\d\s*min of|"
                      r"\d+(\.\d+)?\s*s (interpreted|compiled)\b|in \d+(\.\d+)?\s*s (interpreted|compiled)|"
                      r"on this (shared |2-core )?machine")
COMMAND = re.compile(r"`(\$ )?(quadflow |python |bench/)[^`]*`")


def blocks(text: str) -> list[tuple[str, str]]:
    """(kind, text) of each block: 'code' for a fenced block, 'table', else 'para' (split at blank lines)."""
    out, cur, fence = [], [], False
    for line in text.splitlines():
        if line.startswith("```"):
            if fence:
                out.append(("code", "\n".join(cur + [line])))
                cur, fence = [], False
            else:
                if cur:
                    out.append(("para", "\n".join(cur)))
                cur, fence = [line], True
            continue
        if fence:
            cur.append(line)
        elif not line.strip():
            if cur:
                out.append(("para", "\n".join(cur)))
            cur = []
        else:
            cur.append(line)
    if cur:
        out.append(("para", "\n".join(cur)))
    return [("table" if k == "para" and t.lstrip().startswith("|") else k, t) for k, t in out]


def uncited(text: str) -> list[str]:
    """The measured figures without their command (a paragraph, or a table row)."""
    bad = []
    bl = blocks(text)
    for i, (kind, body) in enumerate(bl):
        prev = bl[i - 1] if i else ("", "")
        before = prev[0] == "code" and re.search(r"^(\$ )?(quadflow|python) ", prev[1], re.M)
        if kind == "para" and MEASURED.search(body) and not COMMAND.search(body) and not before:
            bad.append(body.splitlines()[0][:100])
        if kind == "table":
            intro = prev[0] == "para" and COMMAND.search(prev[1])
            for row in body.splitlines():
                if MEASURED.search(row) and not COMMAND.search(row) and not intro and not before:
                    bad.append(row[:100])
    return bad


def test_the_rule_itself():
    assert uncited("It took 98 min of wall time here.") == ["It took 98 min of wall time here."]
    assert uncited("It took 5 min of wall time (`quadflow study x.yaml`).") == []
    assert uncited("```bash\n$ quadflow study x.yaml\n60 runs in 32 s\n```\nabout 110 runs/min.") == []
    assert uncited("| a | 5 us/step |\n|---|---|") == ["| a | 5 us/step |"]
    assert uncited("Measured by `python bench/b.py`:\n\n| a | 5 us/step |") == []
    assert uncited("The step lasts 0.6 s of the dash.") == []


def test_every_readme_figure_cites_its_command():
    assert uncited((ROOT / "README.md").read_text()) == []


def test_the_figures_script_names_every_group_it_measures():
    text = (ROOT / "bench" / "readme_figures.py").read_text()
    for group in ("flagship", "build", "speed", "study", "tuning"):
        assert f'"{group}"' in text


def test_readme_and_docs_describe_the_product_not_its_history():
    history = re.compile(r"\bissues? #?\d+|\bbeing rewritten\b|\bof issue\b", re.I)
    for path in [ROOT / "README.md"] + sorted((ROOT / "docs").glob("*.md")):
        for n, line in enumerate(path.read_text().splitlines(), 1):
            assert not history.search(line), f"{path.name}:{n}: {line.strip()[:100]}"


def test_settling_time_counts_from_the_window_start_as_the_readme_says():
    """A unit step at t = 1 s into 1/(0.5 s + 1): |e| = e^-(t-1)/0.5 leaves the 2 % band for good at
    0.5 ln 50 = 1.956 s after the step; the metric counts from its window's start."""
    import math

    from quadflow.runner.api import simulate
    d = {"diagram": "settle", "solver": {"method": "rk4", "step": 0.001, "stop": 6},
         "blocks": {"r": {"type": "Step", "time": 1.0}, "lag": {"type": "TransferFunction", "num": [1],
                                                                  "den": [0.5, 1]}},
         "connections": ["r.out -> lag.in"], "log": ["r.out", "lag.out"],
         "metrics": [{"name": "from0", "kind": "settling_time", "signal": "lag.out", "reference": "r.out",
                      "window": [0, 6]},
                     {"name": "from_step", "kind": "settling_time", "signal": "lag.out", "reference": "r.out",
                      "window": [1, 6]}]}
    m = simulate(d, engine="interpreted").metrics
    after_step = 0.5 * math.log(50)
    assert abs(m["from_step"] - after_step) < 2e-3
    assert abs(m["from0"] - (1.0 + after_step)) < 2e-3
    readme = (ROOT / "README.md").read_text()
    row = next(line for line in readme.splitlines() if line.startswith("| `metrics` |"))
    assert "settling time (counted from the start of the metric's `window`, not from the step" in row
