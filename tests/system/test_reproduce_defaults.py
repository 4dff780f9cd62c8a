"""`quadflow reproduce` and `quadflow tune` run under the engine's auto (compiled where they can): the
flagship's run.json names the compiled tier, every experiment run records its tier in the report; progress goes
to stderr on a terminal only, never into stdout or a redirected run's output."""
from __future__ import annotations

import json
from pathlib import Path

from quadflow.runner.analysis.tune import tune
from quadflow.runner.cli import main
from quadflow.runner.paper.reproduce import run_experiment, run_flagship

ROOT = Path(__file__).resolve().parents[2]


def test_the_flagship_runs_compiled(tmp_path):
    entry = run_flagship(tmp_path)
    run = json.loads((tmp_path / "hybrid_flight" / "run.json").read_text())
    assert run["engine"]["tier"] == "compiled"
    assert entry["runs"][0]["tier"] == "compiled"
    # the report's figure is the flight path the diagram draws (SVG), the others beside it
    assert entry["png"] == "hybrid_flight_path_xy.svg" and (tmp_path / entry["png"]).stat().st_size > 0
    assert sorted(entry["extra_png"]) == ["hybrid_flight_pitch.svg", "hybrid_flight_position.svg",
                                          "hybrid_flight_supervisor.svg"]


def test_an_experiment_runs_compiled_and_the_report_says_so(tmp_path, capsys):
    entry = run_experiment(ROOT / "diagrams" / "experiments" / "fig15_position_controller.yaml", tmp_path)
    assert {r["tier"] for r in entry["runs"]} == {"compiled"}
    out = tmp_path / "rep"
    assert main(["reproduce", "--only", "fig15", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert captured.out.strip().startswith(f"wrote {out / 'report.md'}") and len(captured.out.splitlines()) == 1
    assert "reproduce" not in captured.err          # no bar when stderr is not a terminal
    assert "(the compiled engine)" in (out / "report.md").read_text()


def test_tune_progress_stays_off_stdout(capsys):
    lines: list[str] = []
    rep = tune(ROOT / "diagrams" / "analysis" / "pi_loop_study.yaml", lines.append, bar=True)
    captured = capsys.readouterr()
    assert captured.out == ""                       # the bar is on stderr, the lines went to the callback
    assert len(lines) >= rep["evaluations"] and lines[0].lstrip().startswith("1 ")
