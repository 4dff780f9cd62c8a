"""The paper's hybrid flight, end to end: the mission flown through the command line, and Fig. 20's drift."""
from __future__ import annotations

import json
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest

from quadflow.runner.cli import main
from quadflow.runner.paper.reproduce import run_experiment

ROOT = Path(__file__).resolve().parents[2]
WAYPOINTS = [[0, 0, 1.5], [2, 0, 1.5], [2, 2, 1.5], [0, 2, 1.5], [0, 0, 1.5], [3.6, 0, 1.5], [0, 0, 0]]


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    out = tmp_path_factory.mktemp("flight")
    code = main(["run", str(ROOT / "diagrams" / "hybrid_flight.yaml"), "--out", str(out), "--no-progress"])
    return code, out


def test_mission_flies_every_waypoint(flight):
    code, out = flight
    assert code == 0
    data = np.load(out / "signals.npz")
    pos = data["plant.position"]
    # every waypoint reached within 10 cm (closest approach; the acceptance bound of the mission)
    for wp in WAYPOINTS:
        assert np.min(np.linalg.norm(pos - wp, axis=1)) < 0.10, wp
    # no crash: never below the floor, attitude bounded (the position loop limits commands to 12 deg; 25 deg
    # leaves room for transients but not for a flip)
    assert pos[:, 2].min() > -1e-6
    assert np.degrees(np.abs(data["plant.euler"][:, :2])).max() < 25.0
    # it ends on the ground at the start
    assert np.linalg.norm(pos[-1] - [0, 0, 0]) < 0.05


def _switches(t, s) -> list[tuple[float, float]]:
    """(time, new value) of each change of a piecewise-constant signal."""
    idx = np.nonzero(np.diff(s) != 0)[0]
    return [(float(t[i + 1]), float(s[i + 1])) for i in idx]


def test_supervisor_switches_mode_and_configuration(flight):
    """The switching pattern the README states, measured on this mission: Aerobatic and X together for the
    first 0.6 s of the dash out (38.03-38.67 s) and of the dash back (46.03-46.65 s), while the demand exceeds
    45 deg; then X alone at the touchdown's impact (55.97-57.91 s), the mode staying Extra Stable."""
    _code, out = flight
    data = np.load(out / "signals.npz")
    t, mode, config = data["time"], data["ctrl.mode"], data["ctrl.config"]
    assert set(np.unique(mode)) == {0.0, 1.0} and set(np.unique(config)) == {0.0, 1.0}
    want_mode = [(38.03, 1.0), (38.67, 0.0), (46.03, 1.0), (46.65, 0.0)]
    want_config = want_mode + [(55.97, 1.0), (57.91, 0.0)]
    for got, want in ((_switches(t, mode), want_mode), (_switches(t, config), want_config)):
        assert [v for _, v in got] == [v for _, v in want]
        assert np.allclose([g for g, _ in got], [w for w, _ in want], atol=0.1), got
    assert np.all(config[mode == 1.0] == 1.0)                      # Aerobatic only with the X frame
    assert np.all(mode[t > 50.0] == 0.0)                            # the touchdown switch is configuration only


def test_plots_metrics_and_record_written(flight):
    _code, out = flight
    for name in ("path_xy.svg", "position.svg", "supervisor.svg", "pitch.svg", "metrics.json", "run.json"):
        assert (out / name).exists(), name
    # the figures are SVG drawn by quadflow's writer: the path figure's two lines are there, named as labelled
    svg = ElementTree.parse(out / "path_xy.svg").getroot()
    texts = ["".join(t.itertext()) for t in svg.iter("{http://www.w3.org/2000/svg}text")]
    assert "Flight path (x-y)" in texts and "actual" in texts and "planned" in texts
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["waypoint_max_miss_m"] < 0.10
    rec = json.loads((out / "run.json").read_text())
    assert rec["status"] == "completed" and rec["seeds"]          # every random source's seed recorded
    assert rec["parameters"]["drift"] == 1


def test_fig20_drift_correction_under_strong_wind(tmp_path):
    entry = run_experiment(ROOT / "diagrams" / "experiments" / "fig20_drift_correction.yaml", tmp_path)
    m = entry["metrics"]
    # Under a 3 m/s cross wind the PD position loop alone holds a steady offset of drag / (m g Kp) ~ 8 cm at
    # the hover points; the drift integration removes it, so the corrected path is clearly closer to the plan.
    assert m["on_cross_track_m"] < m["off_cross_track_m"]
    assert m["drift_ratio_off_over_on"] > 1.5
    # both runs still reach every waypoint within 10 cm
    assert m["on_waypoint_max_miss_m"] < 0.10
    assert (tmp_path / "fig20.png").exists()
