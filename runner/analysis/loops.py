"""Loops files: the loops of a diagram to analyse (where each is broken, what is held open), read and analysed
in one go: margins, crossover and bandwidth of each, and optionally a swept sine against the linearization."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..model.yamlio import YMap, load_yaml_file
from .frequency import LoopSpec, analyse_loop
from .linearize import analysis_plan, linearize
from .signals import AnalysisError, seconds


def load_loops(path: str | Path) -> dict:
    """A loops file: {diagram, ts, at, set, loops: {name: LoopSpec fields}, sweep: {...}}. ``ts`` and ``at``
    must be times in seconds (numbers or expressions such as 1/50); the entry ``lines`` keeps where each key is,
    so that later errors about them name the loops file's line."""
    path = Path(path)
    doc = load_yaml_file(path)
    if not isinstance(doc, dict) or "diagram" not in doc or not isinstance(doc.get("loops"), dict):
        raise AnalysisError("a loops file needs 'diagram' and 'loops: {name: {break_at, ...}}'", file=str(path))
    line = doc.key_line if isinstance(doc, YMap) else (lambda key: None)
    for key in ("ts", "at"):
        if doc.get(key) is not None:
            try:
                seconds(doc[key], key)
            except AnalysisError as exc:
                raise AnalysisError(exc.message, file=str(path), line=line(key)) from None
    loops = [LoopSpec.from_dict(str(n), dict(d), str(path)) for n, d in doc["loops"].items()]
    return {"diagram": path.parent / str(doc["diagram"]), "ts": doc.get("ts"), "at": doc.get("at"),
            "set": {str(k): str(v) for k, v in (doc.get("set") or {}).items()}, "loops": loops,
            "sweep": dict(doc.get("sweep") or {}), "title": str(doc.get("title", "")), "file": str(path),
            "lines": {k: line(k) for k in ("ts", "at", "sweep", "loops", "diagram") if k in doc}}


def analyse_loops(spec: dict, overrides: dict | None = None, sweep: bool = False) -> list[dict]:
    """Every loop of a loops file: its numbers, and with ``sweep`` the swept-sine deviation from the model."""
    from .swept_sine import swept_sine
    file, lines = spec.get("file"), spec.get("lines", {})
    if sweep and spec["at"] is None:
        raise AnalysisError("--sweep needs 'at:', the time the excitation starts (a point the diagram is simulated "
                            "to, e.g. 'at: 2.0' for the hover the flight loops reach), in seconds",
                            file=file, line=lines.get("sweep") or lines.get("loops"))
    if sweep and spec["ts"] is None:
        raise AnalysisError("--sweep needs 'ts:', the sample period of the excitation and of the sampled loop "
                            "model, in seconds (e.g. 'ts: 1/50')", file=file,
                            line=lines.get("sweep") or lines.get("loops"))
    out = []
    plans: dict = {}
    for lp in spec["loops"]:
        sets = dict(spec["set"], **lp.set, **(overrides or {}))
        key = tuple(sorted(sets.items()))
        plan = plans[key] if key in plans else plans.setdefault(key, analysis_plan(spec["diagram"], sets))
        try:
            res = analyse_loop(plan, lp, at=spec["at"], ts=spec["ts"])
        except AnalysisError as exc:
            key = getattr(exc, "field", None)
            if file is None or key not in ("ts", "at") or exc.file not in (None, plan.diagram.file):
                raise
            # the value came from the loops file: name its line (the diagram stays in the message)
            raise AnalysisError(f"{key}: {exc.message} (diagram {plan.diagram.file})", file=file,
                                line=lines.get(key), block=exc.block) from None
        row = {"result": res, **res.summary()}
        if sweep:
            sw = spec["sweep"]
            amp = sw.get("amplitude", {})
            amp = float(amp.get(lp.name, 0.01)) if isinstance(amp, dict) else float(amp)
            w = sw.get("frequencies") or list(np.logspace(np.log10(0.7), np.log10(140), 10))
            ss = swept_sine(spec["diagram"], lp.break_at, [lp.break_at], w, spec["ts"], amp, start=spec["at"],
                            samples=int(sw.get("samples", 512)), settle=int(sw.get("settle", 2)), open=lp.open,
                            overrides=sets)
            L = -linearize(plan, [lp.break_at], [lp.break_at], at=spec["at"], ts=spec["ts"],
                           openings=[lp.break_at] + list(lp.open))
            z = np.exp(1j * ss.frequencies * L.dt) if L.dt else 1j * ss.frequencies
            ratio = ss.loop_gain(lp.break_at) / np.ravel(L(z))
            row["sweep_max_db"] = float(np.max(np.abs(20 * np.log10(np.abs(ratio)))))
            row["sweep_max_deg"] = float(np.max(np.abs(np.degrees(np.angle(ratio)))))
            row["sweep_frequencies"] = [float(v) for v in ss.frequencies]
        out.append(row)
    return out
