"""The waypoint metric judges each waypoint in its own phase of the mission and the landing by its final error
(hand-made trajectories whose misses are known by construction)."""
from __future__ import annotations

import numpy as np
import pytest

from quadflow.blocks.core.errors import DiagramError
from quadflow.runner.results.metrics import compute_metrics, hold_phases, waypoint_misses

DT = 0.01


class FakeResults:
    """The two members compute_metrics reads: time and results[signal]."""

    def __init__(self, time, **signals):
        self.time = time
        self._s = {k.replace("__", "."): v for k, v in signals.items()}

    def __getitem__(self, key):
        return self._s[key]


def mission(segments):
    """Target samples from [(duration s, start point, end point)]: linear moves, holds when start == end."""
    rows = []
    for dur, a, b in segments:
        n = int(round(dur / DT))
        a, b = np.asarray(a, float), np.asarray(b, float)
        rows += [a + (b - a) * (k + 1) / n for k in range(n)] if np.any(a != b) else [a] * n
    return np.array(rows)


START, UP, SIDE = [0, 0, 0], [0, 0, 1.5], [2, 0, 1.5]
# take off, hold, fly to SIDE, hold, back to UP, hold, land, hold on the ground
SEGMENTS = [(1, START, START), (3, START, UP), (4, UP, UP), (4, UP, SIDE), (4, SIDE, SIDE), (4, SIDE, UP),
            (4, UP, UP), (3, UP, START), (4, START, START)]
TARGET = mission(SEGMENTS)
TIME = np.arange(len(TARGET)) * DT


def spec(**kw):
    return [{"name": "miss", "kind": "waypoints_max_miss", "signal": "plant.position", "target": "mission.pos",
             **kw}]


def test_hold_phases_are_the_held_targets():
    phases = hold_phases(TARGET)
    held = [TARGET[a].tolist() for a, _ in phases]
    assert held == [START, UP, SIDE, UP, START]
    # a hold begins at the sample where the moving target arrives and lasts until it moves on
    assert [round((b - a) * DT, 2) for a, b in phases] == [0.99, 4.0, 4.0, 4.0, 4.0]


def test_a_missed_landing_fails():
    # the drone follows the target exactly, but never comes down from its last hover: 1.5 m above the
    # landing point at the end. Judged by the closest approach over the whole flight (the old metric),
    # the landing point would score 0: the drone started there.
    pos = TARGET.copy()
    pos[np.arange(len(pos)) * DT >= 23.0] = UP
    m = compute_metrics(spec(waypoints=[UP, SIDE, UP, START]), FakeResults(TIME, plant__position=pos,
                                                                             mission__pos=TARGET))
    assert m["miss.each"] == [0.0, 0.0, 0.0, 1.5]
    assert m["miss"] == pytest.approx(1.5)


def test_landing_judged_by_its_final_error_not_by_passing_through():
    # the drone touches the landing point at t = 24.5 s but drifts 0.3 m sideways before the end
    pos = TARGET.copy()
    t = np.arange(len(pos)) * DT
    late = t > 25.0
    pos[late, 0] = np.minimum(0.3, (t[late] - 25.0) * 0.5)
    misses = waypoint_misses(pos, TARGET)
    assert misses[-1] == pytest.approx(0.3)


def test_a_repeated_waypoint_is_judged_at_each_visit():
    # the drone reaches UP on the way out, but on the way back stops 0.4 m short of it (x = 0.4) for the whole
    # hold: the second visit misses by 0.4 m even though the first was exact
    pos = TARGET.copy()
    t = np.arange(len(pos)) * DT
    back = (t >= 16.0) & (t < 20.0)
    pos[back] = [0.4, 0, 1.5]
    pos[(t >= 20.0)] = TARGET[t >= 20.0] + [0.4, 0, 0]
    pos[-1] = START                                         # lands on the spot at the very end
    misses = waypoint_misses(pos, TARGET, [UP, SIDE, UP, START])
    assert misses == pytest.approx([0.0, 0.0, 0.4, 0.0])


def test_a_waypoint_crossed_outside_its_phase_earns_nothing():
    # the drone flies through SIDE during the take-off phase (an early excursion), then holds 0.25 m short of
    # it (x = 1.75) during SIDE's own hold: the miss is 0.25, not 0
    pos = TARGET.copy()
    t = np.arange(len(pos)) * DT
    pos[(t > 2.0) & (t < 2.2)] = SIDE
    hold = (t >= 11.5) & (t < 16.0)           # SIDE is held from t = 11.99 s to 16 s
    pos[hold] = [1.75, 0, 1.5]
    assert waypoint_misses(pos, TARGET, [SIDE]) == pytest.approx([0.25])


def test_errors_name_what_is_wrong():
    res = FakeResults(TIME, plant__position=TARGET, mission__pos=TARGET)
    with pytest.raises(DiagramError, match="never the held target"):
        compute_metrics(spec(waypoints=[SIDE, UP, SIDE]), res)      # SIDE is held only once, before the 2nd UP
    with pytest.raises(DiagramError, match="needs 'target'"):
        compute_metrics([{"name": "m", "kind": "waypoints_max_miss", "signal": "plant.position",
                          "waypoints": [UP]}], res)
