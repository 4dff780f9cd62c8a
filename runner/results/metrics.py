"""Metrics of a run, declared as data in a diagram's ``metrics:`` section.

Each entry: ``{name, kind, signal, reference?, window?: [t0, t1], scale?, ...}`` where signal and reference are
logged signals (``block.port`` or ``block.port[i]``) and ``reference`` may also be a number. Kinds:

- ``rms_error``, ``max_error``, ``iae`` (integral of |e| dt, trapezoid): e = signal - reference over the window;
- ``rms``, ``max_abs``, ``min``, ``final``, ``mean``: of the signal alone (over every sample and element);
- ``spread_rms``: RMS of a vector signal's elements about their mean at each sample (e.g. the four motor
  throttles: the differential throttle the attitude control spends, its control effort);
- ``overshoot`` (percent of the step from the window's first reference value to its final one), and
  ``settling_time`` (first time after which |e| stays within ``band`` (default 2 %) of the step size);
- ``switches``: number of changes of a (piecewise constant) signal;
- ``cross_track``: RMS distance of an x-y path (``signal`` = x, ``y`` = y) from the polyline ``path``
  ([[x, y], ...]), and ``max_cross_track`` its maximum;
- ``waypoints_max_miss``: the largest miss of the position signal (a (3,) signal) over the mission's
  waypoints, each judged in its own phase (:func:`waypoint_misses`): ``target`` is the mission's target signal
  (Waypoints.pos), ``waypoints`` [[x, y, z], ...] the held targets to judge, in mission order (default: every
  one); the per-waypoint misses are reported as ``<name>.each``.
A signal may name one element (``plant.euler[1]``) or a range of them (``plant.euler[0:2]``). All values are in
the signals' units times ``scale`` (default 1).

``until`` (any kind) names a logged scalar signal whose final value is a time (s) at which the window closes
early: the metric is computed over the samples with t <= min(window end, that time). A flight that ends in a
crash logs ``crash_time`` (the time until a crash, the crash's time after it), so ``until: vehicle.crash_time``
computes the metric over the flight's data up to the crash and never over the wreck; a flight that ends before
the window opens has no data for it, and the metric is NaN (missing), not an error.

``validate_metrics`` checks the whole section before the first step (``check``, and so ``run``): kinds, the
keys each kind takes, signals logged with the shape each kind needs (elements and ranges in range), windows
inside the run."""
from __future__ import annotations

import re
from typing import Any

import numpy as np

from quadflow.blocks.core.errors import DiagramError, QuadflowError

SIGNAL_RE = re.compile(r"^(.*)\[(\d+)\]$")
RANGE_RE = re.compile(r"^(.*)\[(\d+):(\d+)\]$")
KINDS = ("rms_error", "max_error", "iae", "rms", "max_abs", "min", "spread_rms", "final", "mean", "overshoot",
         "settling_time", "switches", "cross_track", "max_cross_track", "waypoints_max_miss")


COMMON_KEYS = {"name", "kind", "signal", "window", "scale", "until"}
KIND_KEYS = {"rms_error": {"reference"}, "max_error": {"reference"}, "iae": {"reference"},
             "overshoot": {"reference"}, "settling_time": {"reference", "band"},
             "cross_track": {"y", "path"}, "max_cross_track": {"y", "path"},
             "waypoints_max_miss": {"waypoints", "target"}}
REQUIRED_KEYS = {"rms_error": {"reference"}, "max_error": {"reference"}, "iae": {"reference"},
                 "overshoot": {"reference"}, "settling_time": {"reference"}, "cross_track": {"y", "path"},
                 "max_cross_track": {"y", "path"}, "waypoints_max_miss": {"target"}}
# the sample shape each kind needs of its signal: "scalar", "vector" (1-D), "any", or a fixed shape
SIGNAL_SHAPE = {"overshoot": "scalar", "settling_time": "scalar", "final": "scalar", "switches": "scalar",
                "cross_track": "scalar", "max_cross_track": "scalar", "spread_rms": "vector",
                "waypoints_max_miss": (3,)}


def series_shape(sig: object, shapes: dict[str, tuple]) -> tuple:
    """The shape of one sample of a signal reference ``block.port``, ``block.port[i]`` or ``block.port[i:j]``;
    raises ValueError saying what is wrong (not logged, index or range out of bounds, indexing a scalar)."""
    if not isinstance(sig, str) or not sig:
        raise ValueError(f"expected a logged signal 'block.port' or 'block.port[i]', got {sig!r}")
    m, r = SIGNAL_RE.match(sig), RANGE_RE.match(sig)
    label = m.group(1) if m else r.group(1) if r else sig
    if label not in shapes:
        raise ValueError(f"signal '{label}' is not logged (add it to 'log:')")
    shape = shapes[label]
    if not (m or r):
        return shape
    if shape == ():
        raise ValueError(f"'{sig}': {label} is a scalar, it has no components")
    if m:
        if int(m.group(2)) >= shape[0]:
            raise ValueError(f"'{sig}': index {m.group(2)} out of range ({label} has {shape[0]} components)")
        return tuple(shape[1:])
    i, j = int(r.group(2)), int(r.group(3))
    if not i < j <= shape[0]:
        raise ValueError(f"'{sig}': range {i}:{j} is not within the {shape[0]} components of {label}")
    return (j - i,) + tuple(shape[1:])


def _shape_ok(shape: tuple, want) -> bool:
    if want == "any":
        return True
    if want == "scalar":
        return shape == ()
    if want == "vector":
        return len(shape) == 1
    return shape == want


def _describe(want) -> str:
    return {"scalar": "a scalar", "vector": "a vector", (): "a scalar"}.get(want, f"a {want}")


def _number(v: object) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v)


def _points(v: object, dim: int, least: int) -> bool:
    return isinstance(v, list) and len(v) >= least and all(
        isinstance(p, list) and len(p) == dim and all(_number(c) for c in p) for p in v)


def validate_metrics(specs: object, shapes: dict[str, tuple], file: str, lines: list[dict] | None = None,
                     span: tuple[float, float] | None = None) -> None:
    """Check a ``metrics:`` section against the logged signals (label -> sample shape) and the run's time span;
    raises DiagramError with the file and the line of the offending entry or key."""
    if specs is None:
        return
    lines = lines or []

    def fail(msg: str, i: int | None, key: str | None = None):
        at = lines[i] if i is not None and i < len(lines) else {}
        raise DiagramError(f"metrics: {msg}", file=file, line=at.get(key, at.get("")) if at else None)

    if not isinstance(specs, list):
        fail("expected a list of {name, kind, signal, ...}", None)
    names: dict[str, int] = {}
    for i, spec in enumerate(specs):
        if not isinstance(spec, dict):
            fail(f"each entry is a mapping {{name, kind, signal, ...}}, got {spec!r}", i)
        kind = spec.get("kind")
        if kind not in KINDS:
            fail(f"unknown kind {kind!r} (expected one of {', '.join(KINDS)})", i, "kind")
        allowed = COMMON_KEYS | KIND_KEYS.get(kind, set())
        for key in spec:
            if key not in allowed:
                fail(f"{kind} takes no '{key}' (it takes {', '.join(sorted(allowed))})", i, key)
        for key in sorted({"signal"} | REQUIRED_KEYS.get(kind, set())):
            if key not in spec:
                fail(f"{kind} needs '{key}'", i)
        name = spec.get("name", f"{kind}({spec['signal']})")
        if not isinstance(name, str) or not name:
            fail(f"name must be a text, got {name!r}", i, "name")
        if name in names:
            fail(f"two metrics are named '{name}' (first is entry {names[name] + 1})", i, "name")
        names[name] = i
        got = {}
        for key in ("signal", "y", "target", "until") + (("reference",) if not _number(spec.get("reference"))
                                                         else ()):
            if key in spec:
                try:
                    got[key] = series_shape(spec[key], shapes)
                except ValueError as exc:
                    fail(f"'{name}' {key}: {exc}", i, key)
        want = {"signal": SIGNAL_SHAPE.get(kind, "any"), "y": "scalar", "target": (3,), "until": "scalar",
                "reference": got.get("signal") if kind in ("rms_error", "max_error", "iae") else "scalar"}
        for key, shape in got.items():
            if not _shape_ok(shape, want[key]):
                fail(f"'{name}' {key}: {kind} needs {_describe(want[key])} signal, {spec[key]} has shape "
                     f"{shape}", i, key)
        if "scale" in spec and not _number(spec["scale"]):
            fail(f"'{name}' scale: expected a number, got {spec['scale']!r}", i, "scale")
        if "band" in spec and not (_number(spec["band"]) and 0 < spec["band"] < 1):
            fail(f"'{name}' band: expected a fraction of the step between 0 and 1, got {spec['band']!r}", i, "band")
        if "path" in spec and not _points(spec["path"], 2, 2):
            fail(f"'{name}' path: expected at least two [x, y] points", i, "path")
        if "waypoints" in spec and not _points(spec["waypoints"], 3, 1):
            fail(f"'{name}' waypoints: expected a list of [x, y, z] points", i, "waypoints")
        if "window" in spec:
            w = spec["window"]
            if not (isinstance(w, list) and len(w) == 2 and all(_number(v) for v in w) and w[0] <= w[1]):
                fail(f"'{name}' window: expected [t0, t1] in seconds with t0 <= t1, got {w!r}", i, "window")
            if span is not None and (w[1] < span[0] or w[0] > span[1]):
                fail(f"'{name}' window: {w} holds no time of the run ({span[0]:g} to {span[1]:g} s)", i, "window")


def _signal(results, sig: str, file: str):
    m = re.match(r"^(.*)\[(\d+)\]$", sig)
    r = re.match(r"^(.*)\[(\d+):(\d+)\]$", sig)
    try:
        if r:
            return np.asarray(results[r.group(1)], dtype=float)[:, int(r.group(2)):int(r.group(3))]
        if m:
            return np.asarray(results[m.group(1)], dtype=float)[:, int(m.group(2))]
        return np.asarray(results[sig], dtype=float)
    except (KeyError, IndexError) as exc:
        raise DiagramError(f"metrics: {exc}", file=file) from None


def _window(results, spec, file: str = ""):
    """The samples of the metric's window: t0 <= t <= t1, t1 closed early at the final value of ``until``."""
    t = results.time
    t0, t1 = spec.get("window", [t[0], t[-1]])
    t1 = float(t1)
    if "until" in spec:
        end = _signal(results, spec["until"], file)
        if len(end) and np.isfinite(end[-1]):
            t1 = min(t1, float(end[-1]))
    return (t >= float(t0)) & (t <= t1)


def point_to_polyline(px: np.ndarray, py: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Distance of each point (px, py) to the closest point of the polyline ``path`` (N x 2)."""
    best = np.full(px.shape, np.inf)
    for (ax, ay), (bx, by) in zip(path[:-1], path[1:]):
        dx, dy = bx - ax, by - ay
        seg2 = dx * dx + dy * dy
        u = np.clip(((px - ax) * dx + (py - ay) * dy) / seg2, 0.0, 1.0) if seg2 > 0 else np.zeros_like(px)
        best = np.minimum(best, np.hypot(px - (ax + u * dx), py - (ay + u * dy)))
    return best


def hold_phases(target: np.ndarray, tol: float = 1e-9) -> list[tuple[int, int]]:
    """The mission's hold phases: (first, last) sample indices of each maximal run of at least two samples over
    which the target (N x 3) does not move (by more than ``tol`` m from one sample to the next)."""
    if len(target) < 2:
        return []
    still = np.max(np.abs(np.diff(target, axis=0)), axis=1) <= tol   # sample k+1 where sample k was
    edges = np.diff(np.concatenate([[0], still.astype(np.int8), [0]]))
    starts, stops = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]
    return [(int(a), int(b)) for a, b in zip(starts, stops)]


def waypoint_misses(pos: np.ndarray, target: np.ndarray, waypoints=None, tol: float = 1e-6) -> list[float]:
    """Miss (m) of each waypoint, judged in its own phase of the mission.

    A waypoint's phase is the hold in which the mission's target sits on it: from the sample where the
    (moving) target arrives there to the last sample before it moves on. Its miss is the closest approach of
    the position within that phase, so a point crossed earlier in the flight, or a repeated waypoint's other
    visit, earns nothing. The mission's last phase, if it lasts to the end of the record (the landing), is
    judged by its final error instead: where the drone ends. ``waypoints`` (K x 3) are matched in order to the
    hold phases whose target they equal (within ``tol`` m), each after the previous match; None judges every
    hold. Raises ValueError naming a waypoint that is never held in order."""
    phases = hold_phases(target)
    if waypoints is None:
        chosen = phases
    else:
        chosen, k = [], 0
        for n, wp in enumerate(np.asarray(waypoints, dtype=float).reshape(-1, 3)):
            while k < len(phases) and np.max(np.abs(target[phases[k][0]] - wp)) > tol:
                k += 1
            if k == len(phases):
                raise ValueError(f"waypoint {n} {wp.tolist()} is never the held target of the mission "
                                 f"(after the waypoints before it)")
            chosen.append(phases[k])
            k += 1
    misses = []
    last = len(pos) - 1
    for first, end in chosen:
        wp = target[first]
        if end == last:
            misses.append(float(np.linalg.norm(pos[last] - wp)))
        else:
            misses.append(float(np.min(np.linalg.norm(pos[first:end + 1] - wp, axis=1))))
    return misses


def compute_metrics(specs: list[dict], results, file: str = "") -> dict[str, Any]:
    """Evaluate the metric specs on a run's results; returns {name: value}."""
    out: dict[str, Any] = {}
    distances: dict = {}
    if not isinstance(specs, list):
        raise DiagramError("metrics: expected a list of {name, kind, signal, ...}", file=file)
    for spec in specs:
        if not isinstance(spec, dict) or "kind" not in spec or "signal" not in spec:
            raise DiagramError(f"metrics: each entry needs 'kind' and 'signal', got {spec!r}", file=file)
        kind = spec["kind"]
        if kind not in KINDS:
            raise DiagramError(f"metrics: unknown kind '{kind}' (expected one of {', '.join(KINDS)})", file=file)
        name = spec.get("name", f"{kind}({spec['signal']})")
        scale = float(spec.get("scale", 1.0))
        w = _window(results, spec, file)
        t = results.time[w]
        y = _signal(results, spec["signal"], file)[w]
        ref = spec.get("reference")
        r = None
        if ref is not None:
            r = np.full(y.shape, float(ref)) if isinstance(ref, (int, float)) else _signal(results, ref, file)[w]
        e = (y - r) if r is not None else None
        if kind in ("rms_error", "max_error", "iae", "overshoot", "settling_time") and e is None:
            raise DiagramError(f"metrics: '{name}' ({kind}) needs a reference", file=file)
        if len(t) == 0 and "until" in spec:
            out[name] = float("nan")        # the run ended (its 'until' time) before the window opened
            continue
        if len(t) == 0:
            raise DiagramError(f"metrics: '{name}': the window holds no samples", file=file)
        if kind == "rms_error":
            v = float(np.sqrt(np.mean(e ** 2))) * scale
        elif kind == "max_error":
            v = float(np.max(np.abs(e))) * scale
        elif kind == "iae":
            v = float(np.trapezoid(np.abs(e), t)) * scale
        elif kind == "rms":
            v = float(np.sqrt(np.mean(y ** 2))) * scale
        elif kind == "max_abs":
            v = float(np.max(np.abs(y))) * scale
        elif kind == "min":
            v = float(np.min(y)) * scale
        elif kind == "spread_rms":
            if y.ndim != 2:
                raise DiagramError(f"metrics: '{name}' (spread_rms) needs a vector signal", file=file)
            v = float(np.sqrt(np.mean((y - y.mean(axis=1, keepdims=True)) ** 2))) * scale
        elif kind == "final":
            v = float(y[-1]) * scale
        elif kind == "mean":
            v = float(np.mean(y)) * scale
        elif kind == "overshoot":
            step = r[-1] - r[0] if abs(r[-1] - r[0]) > 0 else r[-1]
            peak = np.max((y - r[-1]) * np.sign(step)) if step != 0 else 0.0
            v = float(max(0.0, peak) / abs(step) * 100.0) if step != 0 else 0.0
        elif kind == "settling_time":
            band = float(spec.get("band", 0.02))
            size = abs(r[-1] - r[0]) or abs(r[-1]) or 1.0
            outside = np.nonzero(np.abs(y - r[-1]) > band * size)[0]
            v = float(t[outside[-1] + 1] - t[0]) if len(outside) and outside[-1] + 1 < len(t) else (
                float("nan") if len(outside) else 0.0)
        elif kind == "switches":
            v = int(np.count_nonzero(np.diff(y) != 0))
        elif kind in ("cross_track", "max_cross_track"):
            py = _signal(results, spec["y"], file)[w]
            path = np.asarray(spec["path"], dtype=float)
            # the RMS and the maximum of one path are usually both asked for: the distances computed once
            key = (spec["signal"], spec["y"], path.tobytes(), path.shape, w.tobytes())
            d = distances.get(key)
            if d is None:
                d = distances[key] = point_to_polyline(y, py, path)
            v = float(np.sqrt(np.mean(d ** 2)) if kind == "cross_track" else np.max(d)) * scale
        else:  # waypoints_max_miss
            if "target" not in spec:
                raise DiagramError(f"metrics: '{name}' (waypoints_max_miss) needs 'target': the mission's target "
                                   f"signal (e.g. mission.pos), to judge each waypoint in its own phase", file=file)
            pos = _signal(results, spec["signal"], file)[w]
            target = _signal(results, spec["target"], file)[w]
            try:
                misses = waypoint_misses(pos, target, spec.get("waypoints"))
            except ValueError as exc:
                raise DiagramError(f"metrics: '{name}': {exc}", file=file) from None
            if not misses:
                raise DiagramError(f"metrics: '{name}': the target never holds still in the window", file=file)
            v = max(misses) * scale
            out[name + ".each"] = [round(m, 6) for m in misses]
        out[name] = v
    return out


def metric_specs(plan, specs: list | None) -> tuple[list[dict], list[str]]:
    """The metrics a run's row holds (a study's or an ensemble's): ``specs`` names the diagram's declared metrics
    or gives specs (None: every declared one); with none at all, the final value of each scalar logged signal.
    Returns (the specs, the row's column names)."""
    declared = plan.diagram.extra.get("metrics") or []
    by_name = {m.get("name", f"{m.get('kind')}({m.get('signal')})"): m for m in declared if isinstance(m, dict)}
    if specs is None:
        chosen = list(declared)
    else:
        chosen = []
        for m in specs:
            if isinstance(m, str):
                if m not in by_name:
                    raise QuadflowError(f"metrics: the diagram declares no metric '{m}' (its metrics: "
                                        f"{', '.join(by_name) or 'none'})")
                chosen.append(by_name[m])
            else:
                chosen.append(m)
    if chosen:
        return chosen, [m.get("name", f"{m['kind']}({m['signal']})") for m in chosen]
    return [], [f"final({lab})" for lab, slot in plan.log_slots if plan.slots[slot].shape == ()]
