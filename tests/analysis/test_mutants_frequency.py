"""Mutants of runner/analysis/frequency.py that tests/analysis/test_analysis_frequency.py leaves alive
(bench/mutation.py, docs/testing.md). References are hand-derived: transfer functions evaluated with numpy's
polyval, crossings from polynomials written out here, first-order sampled responses in closed form; one gain
margin also against python-control's polynomial margin. The Bode figure's layout (sizes, offsets, line widths),
which no reference fixes, is pinned as its specification by test_the_bode_figure_layout."""
from __future__ import annotations

import math
from pathlib import Path

import control
import numpy as np
import pytest

from quadflow.runner.analysis import frequency as fq
from quadflow.runner.analysis.frequency import (LoopResult, LoopSpec, analyse_loop, bandwidth, bode_figure,
                                                closed_loop_stable, frequency_grid, margins)
from quadflow.runner.analysis.linearize import analysis_plan
from quadflow.runner.analysis.signals import AnalysisError

TEXTBOOK = Path(__file__).resolve().parents[2] / "diagrams" / "analysis" / "textbook_loop.yaml"


def positive_real_roots(coeffs):
    return sorted(r.real for r in np.roots(coeffs) if abs(r.imag) < 1e-9 and r.real > 0)


# ----------------------------------------------------------------------------------------------- loop specs
def test_loop_spec_from_a_mapping_and_its_errors():
    s = LoopSpec.from_dict("pitch", {"break_at": "a.out", "open": "b.out", "set": {"mode": 1}})
    assert (s.name, s.break_at, s.open, s.reference, s.output, s.set) == ("pitch", "a.out", ["b.out"], None, None,
                                                                          {"mode": "1"})
    s = LoopSpec.from_dict("x", {"break_at": "a.out", "open": ["b.out", "c.out"], "reference": "r.out",
                                 "output": "y.out"})
    assert (s.open, s.reference, s.output, s.set) == (["b.out", "c.out"], "r.out", "y.out", {})
    assert LoopSpec.from_dict("x", {"break_at": "a.out", "open": None}).open == []
    with pytest.raises(AnalysisError, match="loop 'x': .*; break_at is missing"):
        LoopSpec.from_dict("x", {"open": "b.out"})
    with pytest.raises(AnalysisError, match="; unknown opne, outptu$"):
        LoopSpec.from_dict("x", {"break_at": "a.out", "outptu": 1, "opne": 2})


# ----------------------------------------------------------------------------------------------- the grid
def test_the_grid_runs_from_its_low_end_to_just_below_nyquist_or_1000_rad_s():
    w = frequency_grid(control.tf([1], [1, 1], 0.02), 7)
    assert len(w) == 7 and w[0] == pytest.approx(0.01, rel=1e-12)
    assert math.pi / 0.02 * (1 - 1e-8) < w[-1] < math.pi / 0.02
    assert np.allclose(np.diff(np.log(w)), math.log(w[-1] / w[0]) / 6, rtol=1e-9)
    w = frequency_grid(control.tf([1], [1, 1]), 5, 0.5)
    assert w[0] == pytest.approx(0.5, rel=1e-12) and 1e3 * (1 - 1e-8) < w[-1] < 1e3
    assert len(frequency_grid(control.tf([1], [1, 1]))) == 3000


# ----------------------------------------------------------------------------------------------- margins
def test_margins_with_two_phase_crossovers():
    """L = K (s + 1)^2 / (s^3 (s + 10)^2): the phase 2 atan w - 270 - 2 atan(w/10) is -180 deg where
    atan w - atan(w/10) = 45 deg, i.e. w^2 - 9 w + 10 = 0. With K = 200 |L| > 1 at the lower crossing (a
    gain-reduction margin, negative dB) and < 1 at the upper (the gain margin)."""
    K = 200.0
    num, den = K * np.polymul([1, 1], [1, 1]), np.polymul([1, 0, 0, 0], np.polymul([1, 10], [1, 10]))

    def L(w):
        return np.polyval(num, 1j * w) / np.polyval(den, 1j * w)
    w_low, w_high = (9 - math.sqrt(41)) / 2, (9 + math.sqrt(41)) / 2
    got = margins(control.tf(num, den))
    assert got["wpc"] == pytest.approx(w_high, rel=1e-6) and got["wpc_low"] == pytest.approx(w_low, rel=1e-6)
    assert got["gm_db"] == pytest.approx(-20 * math.log10(abs(L(w_high))), abs=1e-5)
    assert got["gm_low_db"] == pytest.approx(-20 * math.log10(abs(L(w_low))), abs=1e-5)
    assert got["gm_db"] > 0 > got["gm_low_db"]
    # |L| = 1: K^2 (w^2 + 1)^2 = w^6 (w^2 + 100)^2, i.e. K (w^2 + 1) = w^3 (w^2 + 100)
    (wgc,) = positive_real_roots([1, 0, 100, -K, 0, -K])
    assert got["wgc"] == pytest.approx(wgc, rel=1e-6)
    pm = 180 + math.degrees(np.angle(L(wgc)))
    assert got["pm_deg"] == pytest.approx(pm, abs=1e-5)
    assert got["delay"] == pytest.approx(math.radians(pm) / wgc, rel=1e-6)


def test_the_smallest_of_several_phase_margins():
    """L = 100 / (s (s^2 + 0.4 s + 100)) crosses |L| = 1 three times (u = w^2 solves
    u ((100 - u)^2 + 0.16 u) = 10^4); the margin is the smallest, on the resonance, not 89.8 deg near 1 rad/s."""
    crossings = [math.sqrt(u) for u in positive_real_roots([1, -200, 1e4 + 0.16, -1e4])]
    assert len(crossings) == 3
    pms = [90 - math.degrees(math.atan2(0.4 * w, 100 - w * w)) for w in crossings]    # phase -90 - atan2(...)
    k = int(np.argmin(pms))
    assert pms[k] < -60 and max(pms) > 89
    got = margins(control.tf([100.0], [1, 0.4, 100, 0]))
    # read on the 3000-point grid: the resonance (0.4 rad/s wide) puts the crossing 0.4 % and 2 deg off
    assert got["pm_deg"] == pytest.approx(pms[k], abs=3) and got["wgc"] == pytest.approx(crossings[k], rel=1e-2)
    assert got["delay"] < 0      # a negative margin's delay is reported as it is
    # the phase is -180 deg only at the resonance, w = 10, where |L| = 100 / (10 * 4): a reduction margin
    assert got["gm_db"] == math.inf and got["wpc_low"] == pytest.approx(10, rel=1e-5)
    assert got["gm_low_db"] == pytest.approx(20 * math.log10(0.4), abs=1e-2)


def test_a_loop_below_unit_gain_everywhere_has_no_crossings():
    """L = 0.5 / (s + 1): |L| <= 0.5 and the phase stays above -90 deg."""
    got = margins(control.tf([0.5], [1, 1]))
    assert got["gm_db"] == math.inf and math.isnan(got["wpc"]) and got["gm_low_db"] is None
    assert math.isnan(got["wpc_low"]) and got["pm_deg"] == math.inf and math.isnan(got["wgc"])
    assert got["delay"] == math.inf


def test_the_stability_margin_of_the_textbook_loop():
    """min |1 + L| for L = 2 / (s (s + 1) (s + 2)) (near 0.93 rad/s), on a fine grid over 0.5-2 rad/s."""
    w = np.logspace(math.log10(0.5), math.log10(2), 200_001)
    L = 2.0 / np.polyval([1, 3, 2, 0], 1j * w)
    assert margins(control.tf([2.0], [1, 3, 2, 0]))["sm"] == pytest.approx(np.min(np.abs(1 + L)), rel=1e-8)


def test_margins_need_one_input_and_one_output():
    with pytest.raises(AnalysisError, match="single-input single-output"):
        margins(control.ss(np.zeros((1, 1)), np.ones((1, 2)), np.ones((1, 1)), np.zeros((1, 2))))


# ----------------------------------------------------------------------------------------------- stability
@pytest.mark.parametrize("k, stable", [(0.5, True), (1.9, True), (2 + 5e-7, True), (2 + 2e-6, False),
                                       (2.5, False)])
def test_a_sampled_integrator_loop(k, stable):
    """L = k / (z - 1): the closed loop's pole is z = 1 - k, stable for |1 - k| < 1 (+1e-6, MARGINAL)."""
    assert closed_loop_stable(control.tf([k], [1, -1], 0.1)) == (stable, pytest.approx(abs(1 - k), rel=1e-9))


@pytest.mark.parametrize("a, stable", [(0.5, True), (1 + 5e-7, True), (1 + 2e-6, False)])
def test_a_continuous_first_order_loop(a, stable):
    """L = 1 / (s - a): the closed loop's pole is s = a - 1, stable below MARGINAL = 1e-6."""
    assert closed_loop_stable(control.tf([1], [1, -a])) == (stable, pytest.approx(a - 1, rel=1e-6, abs=1e-15))


def test_a_static_loop_has_no_poles():
    assert closed_loop_stable(control.tf([0.5], [1], 0.1)) == (True, 0.0)
    assert closed_loop_stable(control.tf([0.5], [1])) == (True, -math.inf)
    assert fq.MARGINAL == 1e-6


# ----------------------------------------------------------------------------------------------- bandwidth
@pytest.mark.parametrize("wc", [2.0, 20.0])
def test_the_bandwidth_of_a_sampled_first_order_lag(wc):
    """T(z) = (1 - a) / (z - a), a = exp(-wc T): |T|^2 = (1 - a)^2 / (1 - 2 a cos wT + a^2), 3 dB below its
    DC value of 1 where cos wT = (1 + a^2 - (1 - a)^2 / q) / (2 a), q = 10^(-3/10)."""
    ts = 0.01
    a = math.exp(-wc * ts)
    q = 10 ** (-0.3)
    w3 = math.acos((1 + a * a - (1 - a) ** 2 / q) / (2 * a)) / ts
    assert bandwidth(control.tf([1 - a], [1, -a], ts)) == pytest.approx(w3, rel=1e-5)


def test_a_response_that_never_falls_3_db_has_no_bandwidth():
    assert bandwidth(control.tf([1], [1], 0.01)) is None
    assert bandwidth(control.tf([1, -0.2], [1, 0.5], 0.01)) is None       # rises: 0.8/1.5 at DC, 1.2/0.5 at pi
    assert bandwidth(control.tf([1, 1], [1, 0], 0.01)) == pytest.approx(
        math.acos(2 * 10 ** (-0.3) - 1) / 0.01, rel=1e-5)                # |1 + 1/z|^2 = 2 + 2 cos wT; zero at pi


def test_the_bandwidth_of_a_continuous_first_order_lag():
    assert bandwidth(control.tf([3], [1, 3])) == pytest.approx(3 * math.sqrt(10 ** 0.3 - 1), rel=1e-9)


# ----------------------------------------------------------------------------------------------- analysis
def test_a_loop_opened_inside_itself_has_no_loop_gain():
    """Opening plant.out as well as the break leaves nothing that returns to the break: L = 0."""
    res = analyse_loop(analysis_plan(TEXTBOOK), LoopSpec("unity", "controller.out",
                                                        open=["controller.out", "plant.out"]))
    assert res.gain_margin_db == math.inf and res.phase_margin_deg == math.inf and res.stable
    assert res.closed is None and res.bandwidth is None
    alone = analyse_loop(analysis_plan(TEXTBOOK), LoopSpec("unity", "controller.out", open=["controller.out"],
                                                           reference="reference.out"))
    assert alone.gain_margin_db == pytest.approx(20 * math.log10(3), abs=1e-5)     # 6 / K, K = 2
    assert alone.closed is None and alone.bandwidth is None                      # no output: no closed loop


def test_the_summary_rounds_and_leaves_missing_numbers_out():
    r = LoopResult("pitch", None, None, 9.5424250943, None, 32.6, math.sqrt(2), 0.7, 0.45, 0.81, 2 * math.pi,
                   True, -0.1234567891)
    assert r.summary() == {
        "loop": "pitch", "gain_margin_db": 9.542425, "gain_reduction_margin_db": None, "phase_margin_deg": 32.6,
        "gain_crossover_rad_s": 0.7, "phase_crossover_rad_s": 1.414214, "stability_margin": 0.45,
        "delay_margin_s": 0.81, "bandwidth_rad_s": 6.283185, "bandwidth_hz": 1.0, "closed_loop_stable": True,
        "max_closed_loop_pole": -0.123457}
    r = LoopResult("x", None, None, math.inf, -3.0, math.inf, math.nan, math.nan, 1.0, math.inf, None, False, 1.5)
    s = r.summary()
    assert s["gain_margin_db"] is None and s["gain_reduction_margin_db"] == -3.0 and s["phase_margin_deg"] is None
    assert s["phase_crossover_rad_s"] is None and s["bandwidth_rad_s"] is None and s["bandwidth_hz"] is None


# ----------------------------------------------------------------------------------------------- Bode figure
def textbook_result(name="unity", ts=None, closed=True):
    """The textbook loop L = 2 / (s (s + 1) (s + 2)) (sampled with a hold when ts is given) as a LoopResult
    with its hand-derived margins: GM 6/K at sqrt 2 rad/s, PM where u (1 + u) (4 + u) = K^2, u = w^2."""
    L = control.tf([2.0], [1, 3, 2, 0])
    T = control.feedback(L, 1)
    if ts:
        L, T = control.c2d(L, ts), control.c2d(T, ts)
    (u,) = positive_real_roots([1, 5, 4, -4])
    wgc = math.sqrt(u)
    pm = 90 - math.degrees(math.atan(wgc) + math.atan(wgc / 2))
    return LoopResult(name, control.ss(L), control.ss(T) if closed else None, 20 * math.log10(3), None, pm,
                      math.sqrt(2), wgc, 0.43, math.radians(pm) / wgc, 1.0, True, -0.2)


def record_figures(monkeypatch, figs: list) -> None:
    """Keep each Figure the Bode plot draws (it draws outside pyplot, on results.plots.file_figure)."""
    from quadflow.runner.results import plots
    make = plots.file_figure

    def recorded(figsize):
        fig = make(figsize)
        figs.append(fig)
        return fig
    monkeypatch.setattr(plots, "file_figure", recorded)

def test_the_bode_figure_draws_the_loops_and_their_margins(tmp_path, monkeypatch):
    """The textbook loop and its closed loop, and the same loop sampled at 50 Hz: magnitudes against polyval,
    L's phase -90 - atan w - atan(w/2) on the branch of (-360, 0], the margins' labels at the crossovers, the
    0 dB, -180 deg and Nyquist lines."""
    figs = []
    record_figures(monkeypatch, figs)
    cont, disc = textbook_result(), textbook_result("sampled", 0.02, closed=False)
    out = bode_figure([cont, disc], tmp_path / "b" / "bode.png", title="textbook")
    assert out == tmp_path / "b" / "bode.png" and out.read_bytes()[:4] == b"\x89PNG"
    (fig,) = figs
    ax_m, ax_p = fig.axes
    w = np.logspace(-1, 3, 1500)
    L = 2.0 / np.polyval([1, 3, 2, 0], 1j * w)
    T = 2.0 / np.polyval([1, 3, 2, 2], 1j * w)
    lines = [ln for ln in ax_m.get_lines() if len(ln.get_xdata()) > 2]
    assert [ln.get_label() for ln in lines] == ["unity: L", "unity: closed loop", "sampled: L"]
    assert np.allclose(lines[0].get_xdata(), w, rtol=1e-6)
    assert np.allclose(lines[0].get_ydata(), 20 * np.log10(np.abs(L)), atol=1e-6)
    assert np.allclose(lines[1].get_ydata(), 20 * np.log10(np.abs(T)), atol=1e-6)
    assert lines[1].get_linestyle() == "--" and lines[0].get_linestyle() == "-"
    phases = [ln for ln in ax_p.get_lines() if len(ln.get_xdata()) > 2]
    assert np.allclose(phases[0].get_ydata(), -90 - np.degrees(np.arctan(w) + np.arctan(w / 2)), atol=1e-6)
    assert phases[0].get_color() == lines[0].get_color() and phases[1].get_color() == lines[1].get_color()
    wd = np.logspace(-1, math.log10(math.pi / 0.02 * (1 - 1e-9)), 1500)
    assert np.allclose(lines[2].get_xdata(), wd, rtol=1e-6)
    pm, gm = ax_p.texts, ax_m.texts      # one per loop, each loop's label clear of the one before
    assert [t.get_text() for t in pm] == ["PM 32.6 deg"] * 2 and [t.get_text() for t in gm] == ["GM 9.5 dB"] * 2
    for t in pm:
        assert t.xy == pytest.approx((cont.gain_crossover, -180))
    for t in gm:
        assert t.xy == pytest.approx((math.sqrt(2), -20 * math.log10(3)), rel=1e-5)
    assert pm[1].xyann[1] - pm[0].xyann[1] >= pm[0].get_fontsize() > 0 < pm[0].xyann[1]      # above -180
    assert gm[0].xyann[1] - gm[1].xyann[1] >= gm[0].get_fontsize() > 0 > gm[0].xyann[1]      # below the gain
    flat = {tuple(ln.get_ydata()) for ln in ax_m.get_lines() if len(ln.get_xdata()) == 2}
    assert (0, 0) in flat and (-180, -180) in {tuple(ln.get_ydata()) for ln in ax_p.get_lines()}
    for ax in (ax_m, ax_p):
        vertical = [ln.get_xdata()[0] for ln in ax.get_lines() if len(ln.get_xdata()) == 2 and
                    ln.get_xdata()[0] == ln.get_xdata()[1]]
        assert any(v == pytest.approx(math.pi / 0.02) for v in vertical)
    assert ax_p.get_xlabel() == "frequency (rad/s); red: Nyquist" and ax_m.get_title() == "textbook"
    assert ax_m.get_ylabel() == "magnitude (dB)" and ax_p.get_ylabel() == "phase (deg)"
    assert ax_m.get_legend() is not None


def test_the_bode_figure_without_closed_loops_or_nyquist(tmp_path, monkeypatch):
    figs = []
    record_figures(monkeypatch, figs)
    bode_figure([textbook_result()], tmp_path / "bode.png", closed=False)
    ax_m, ax_p = figs[0].axes
    assert [ln.get_label() for ln in ax_m.get_lines() if len(ln.get_xdata()) > 2] == ["unity: L"]
    assert ax_p.get_xlabel() == "frequency (rad/s)" and ax_m.get_title() == ""


def test_the_phase_is_drawn_on_the_branch_of_its_crossover(tmp_path, monkeypatch):
    """L = 1 / (s + 1)^4 with a crossover marked where its phase -4 atan w is -359.5 deg: that value is in
    (-360, 0], so the curve is drawn as it is, not shifted by 360 deg."""
    figs = []
    record_figures(monkeypatch, figs)
    L = control.ss(control.tf([1], np.polymul([1, 2, 1], [1, 2, 1])))
    wgc = math.tan(math.radians(359.5 / 4))
    bode_figure([LoopResult("lag4", L, None, math.inf, None, -179.5, math.nan, wgc, 0.5, math.inf, None, True,
                            -1.0)], tmp_path / "bode.png")
    w = np.logspace(-1, 3, 1500)
    (phase,) = [ln for ln in figs[0].axes[1].get_lines() if len(ln.get_xdata()) > 2]
    assert np.allclose(phase.get_ydata(), -4 * np.degrees(np.arctan(w)), atol=1e-6)


def test_a_crossover_phase_beyond_minus_360_is_brought_into_range(tmp_path, monkeypatch):
    """L = 1 / (s + 1)^5, crossover marked where -5 atan w is -400 deg: L's curve is drawn 360 deg up (the
    crossover at -40 deg); the closed loop's, dashed, as it is."""
    figs = []
    record_figures(monkeypatch, figs)
    den = np.polymul(np.polymul([1, 2, 1], [1, 2, 1]), [1, 1])
    L = control.ss(control.tf([1], den))
    T = control.ss(control.tf([1], np.polyadd(den, [1])))
    wgc = math.tan(math.radians(400 / 5))
    bode_figure([LoopResult("lag5", L, T, math.inf, None, -220.0, math.nan, wgc, 0.5, math.inf, None, True,
                            -1.0)], tmp_path / "bode.png")
    w = np.logspace(-1, 3, 1500)
    loop, closed = [ln for ln in figs[0].axes[1].get_lines() if len(ln.get_xdata()) > 2]
    assert np.allclose(loop.get_ydata(), 360 - 5 * np.degrees(np.arctan(w)), atol=1e-6)
    ref = np.degrees(np.unwrap(np.angle(1 / np.polyval(np.polyadd(den, [1]), 1j * w))))
    assert np.allclose(closed.get_ydata(), ref, atol=1e-6) and closed.get_ydata()[-1] < -360


@pytest.mark.parametrize("error", [TypeError, ValueError, np.linalg.LinAlgError])
def test_a_loop_that_minreal_cannot_reduce_is_analysed_as_it_is(monkeypatch, error):
    def fails(sys, *args, **kw):
        raise error("minreal failed")
    monkeypatch.setattr(fq.control, "minreal", fails)
    res = analyse_loop(analysis_plan(TEXTBOOK), LoopSpec("unity", "controller.out"))
    assert res.gain_margin_db == pytest.approx(20 * math.log10(3), abs=1e-5)       # 6 / K, K = 2


# ----------------------------------------------------------------------------------------------- the full run's
# survivors (all 273 mutants of the default operator set)
def test_a_gain_margin_between_1_and_2_is_a_margin_above_not_a_reduction_margin():
    """L = 4 / (s (s + 1) (s + 2)): |L(j sqrt 2)| = 4/6, so the gain margin is 1.5 (3.52 dB) at sqrt 2 rad/s
    and there is no -180 deg crossing with |L| > 1; python-control's polynomial margin agrees."""
    L = control.tf([4.0], [1, 3, 2, 0])
    got = margins(L)
    assert got["gm_db"] == pytest.approx(20 * math.log10(1.5), abs=1e-6)
    assert got["wpc"] == pytest.approx(math.sqrt(2), rel=1e-6)
    assert got["gm_low_db"] is None and math.isnan(got["wpc_low"])
    gm, pm, wpc, wgc = control.margin(L)
    assert got["gm_db"] == pytest.approx(20 * math.log10(gm), abs=1e-6)
    assert got["pm_deg"] == pytest.approx(pm, abs=1e-5) and got["wgc"] == pytest.approx(wgc, rel=1e-6)


def test_the_delay_margin_of_a_crossover_below_1_rad_s():
    """L = 0.5 / s (an integrator): |L| = 1 at 0.5 rad/s, PM 90 deg, so the delay margin is (pi/2) / 0.5 s."""
    got = margins(control.tf([0.5], [1, 0]))
    assert got["wgc"] == pytest.approx(0.5, rel=1e-6) and got["pm_deg"] == pytest.approx(90, abs=1e-6)
    assert got["delay"] == pytest.approx(math.pi, rel=1e-6)
    assert got["gm_db"] == math.inf and got["gm_low_db"] is None


@pytest.mark.parametrize("f, refused", [(1.004, False), (0.996, True)])
def test_the_shortest_sample_time_of_a_loop_analysis(f, refused):
    """LOOP_RESOLUTION: ts |lambda| >= 100 MARGINAL = 1e-4, |lambda| the diagram's fastest mode at the operating
    point: the textbook diagram runs closed, s^3 + 3 s^2 + 2 s + K with K = 2 (|lambda| = 2.52 rad/s). A sample
    time 0.4 % above 1e-4 / |lambda| is accepted, 0.4 % below refused."""
    fastest = max(abs(np.roots([1, 3, 2, 2.0])))
    ts = f * 1e-4 / fastest
    plan = analysis_plan(TEXTBOOK)
    spec = LoopSpec("unity", "controller.out")
    if refused:
        with pytest.raises(AnalysisError, match="too short"):
            analyse_loop(plan, spec, ts=ts)
    else:
        res = analyse_loop(plan, spec, ts=ts)
        assert res.stable and res.loop.dt == ts


def test_minreal_prints_nothing(capsys):
    """python-control's minreal reports the states it removed when verbose; the analysis writes no such line.
    (s + 1) / ((s + 1) (s + 2)) reduces to 1 / (s + 2)."""
    sys = control.ss(control.tf([1, 1], [1, 3, 2]))
    red = fq._minreal(control.ss(sys.A, sys.B, sys.C, sys.D))
    analyse_loop(analysis_plan(TEXTBOOK), LoopSpec("unity", "controller.out", open=["controller.out", "plant.out"]))
    assert capsys.readouterr().out == ""
    assert red.nstates == 1 and red.poles() == pytest.approx([-2.0])


@pytest.mark.parametrize("error", [TypeError, ValueError, np.linalg.LinAlgError])
def test_a_continuous_bandwidth_that_python_control_cannot_compute_is_none(monkeypatch, error):
    def fails(sys, *args, **kw):
        raise error("bandwidth failed")
    monkeypatch.setattr(fq.control, "bandwidth", fails)
    assert bandwidth(control.tf([3], [1, 3])) is None


def test_the_bandwidth_of_continuous_models_without_one():
    """A two-input model (control.bandwidth: TypeError, SISO only), a static gain (inf) and an integrator
    (nan: its DC gain is infinite) have no bandwidth."""
    assert bandwidth(control.ss(-np.eye(2), np.eye(2), np.eye(2), np.zeros((2, 2)))) is None
    assert bandwidth(control.tf([2], [1])) is None and bandwidth(control.tf([1], [1, 0])) is None


def test_the_sampled_bandwidth_is_measured_from_the_grids_low_end():
    """The low-frequency value is |T| at 1e-3 rad/s, the grid's first point. T(z) = (1 - a) / (z - a), ts = 1 s,
    a = exp(-wc), wc = 2e-3 rad/s: |T|^2 = (1 - a)^2 / D, D(w) = (1 - a)^2 + 4 a sin^2(w / 2), already 1 dB
    below DC at 1e-3 rad/s, so 3 dB below that is well above wc; the bandwidth is where D = D(1e-3) / q,
    q = 10^(-3/10)."""
    wc, ts = 2e-3, 1.0
    a = math.exp(-wc * ts)
    D0 = (1 - a) ** 2 + 4 * a * math.sin(1e-3 * ts / 2) ** 2
    w3 = 2 * math.asin(math.sqrt((D0 / 10 ** (-0.3) - (1 - a) ** 2) / (4 * a))) / ts
    assert w3 > 1.2 * wc                             # above the DC-referred corner (about wc)
    assert bandwidth(control.tf([1 - a], [1, -a], ts)) == pytest.approx(w3, rel=1e-5)


def test_a_response_that_falls_3_db_within_the_first_grid_step():
    """T(z) = (z^2 - 2 cos(th) z + 1) / z^2, ts = 1 s: a zero on the unit circle at th rad/s, placed 9/10 of the
    way from the grid's first frequency w0 = 1e-3 to its second w1 (4000 points to pi rad/s), so |T| falls
    19 dB in that step and rises again after it. The bandwidth is interpolated in log frequency inside the
    step, from |T| = 4 |sin((w + th) / 2) sin((w - th) / 2)|."""
    ts = 1.0
    w = np.logspace(-3, math.log10(math.pi * (1 - 1e-9)), 4000)
    th = w[0] + 0.9 * (w[1] - w[0])
    T = control.tf([1, -2 * math.cos(th), 1], [1, 0, 0], ts)

    def db(x):
        return 20 * math.log10(4 * abs(math.sin((x + th) / 2) * math.sin((x - th) / 2)))
    y0, y1 = db(w[0]), db(w[1])
    assert y1 < y0 - 3 < db(w[2])
    x = math.log(w[0]) + (y0 - 3 - y0) * (math.log(w[1]) - math.log(w[0])) / (y1 - y0)
    got = bandwidth(T)
    assert w[0] < got < w[1] and got == pytest.approx(math.exp(x), rel=1e-7)


@pytest.mark.parametrize("ts", [None, 0.1])
def test_the_stability_boundary_is_strict(ts):
    """A closed-loop pole exactly MARGINAL outside the boundary (|z| = 1 + 1e-6, Re s = 1e-6) is unstable:
    tolerated are poles strictly within MARGINAL. L = k / z (or k / s), closed-loop pole -k."""
    m = fq.MARGINAL
    k = (1.0 + m) if ts else -m
    L = control.ss([[0.0]], [[1.0]], [[k]], [[0.0]], ts) if ts else control.ss([[0.0]], [[1.0]], [[k]], [[0.0]])
    assert closed_loop_stable(L) == (False, 1.0 + m if ts else m)


def test_a_zero_loop_and_a_loop_without_crossover_are_drawn(tmp_path, monkeypatch):
    """L = 0 (a loop opened inside itself, |L| exactly 0: drawn at the floor, without a log-of-zero warning)
    and L = 0.5 / (s + 1) (no gain crossover, NaN: its phase -atan w drawn as it is, no PM label)."""
    import warnings
    figs = []
    record_figures(monkeypatch, figs)
    zero = LoopResult("zero", control.ss([[-1.0]], [[1.0]], [[0.0]], [[0.0]]), None, math.inf, None, math.inf,
                      math.nan, math.nan, 1.0, math.inf, None, True, -1.0)
    low = LoopResult("low", control.ss(control.tf([0.5], [1, 1])), None, math.inf, None, math.inf, math.nan,
                     math.nan, 1.0, math.inf, None, True, -1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        bode_figure([zero, low], tmp_path / "bode.png")
    ax_m, ax_p = figs[0].axes
    mags = [ln for ln in ax_m.get_lines() if len(ln.get_xdata()) > 2]
    assert np.all(np.isfinite(mags[0].get_ydata())) and np.all(mags[0].get_ydata() < -5000)
    w = np.logspace(-1, 3, 1500)
    phases = [ln for ln in ax_p.get_lines() if len(ln.get_xdata()) > 2]
    assert np.allclose(phases[1].get_ydata(), -np.degrees(np.arctan(w)), atol=1e-6)
    assert len(ax_p.texts) == 0 and len(ax_m.texts) == 0


def test_the_bode_figure_layout(tmp_path, monkeypatch):
    """The figure as drawn: magnitude over phase on one shared frequency axis with major and minor grid lines,
    into folders it creates, 8 x 6.5 in at 110 dpi (880 x 715 px). The style is pinned as the figure's
    specification (a deliberate layout change updates it): labels at 7 pt, legend 8 pt, title 10 pt; the PM
    label 4 pt right of the crossover and 8 pt above -180 deg, the GM label 12 pt below the gain; each
    further loop's labels 11 pt (PM) and 10 pt (GM) further out; reference lines 0.6 pt; grid alpha 0.3."""
    figs = []
    record_figures(monkeypatch, figs)
    out = bode_figure([textbook_result(), textbook_result("sampled", 0.02, closed=False)],
                      tmp_path / "a" / "b" / "bode.png", title="textbook")
    png = out.read_bytes()
    assert png[12:16] == b"IHDR"
    assert (int.from_bytes(png[16:20], "big"), int.from_bytes(png[20:24], "big")) == (880, 715)
    (fig,) = figs
    assert tuple(fig.get_size_inches()) == (8, 6.5)
    ax_m, ax_p = fig.axes
    assert ax_m.get_shared_x_axes().joined(ax_m, ax_p) and ax_m.get_xlim() == ax_p.get_xlim()
    for ax in (ax_m, ax_p):
        grid = [t.gridline for t in ax.xaxis.get_major_ticks() + ax.xaxis.get_minor_ticks() +
                ax.yaxis.get_major_ticks()]
        assert grid and all(g.get_visible() and g.get_alpha() == 0.3 for g in grid)
        refs = [ln for ln in ax.get_lines() if len(ln.get_xdata()) == 2]
        assert refs and all(ln.get_linewidth() == 0.6 for ln in refs)
    assert [t.get_fontsize() for t in ax_p.texts + ax_m.texts] == [7] * 4
    assert [t.xyann for t in ax_p.texts] == [(4, 8), (4, 19)]
    assert [t.xyann for t in ax_m.texts] == [(4, -12), (4, -22)]
    assert ax_m.get_legend().get_texts()[0].get_fontsize() == 8 and ax_m.title.get_fontsize() == 10


@pytest.mark.parametrize("gm_db, wpc", [(math.inf, math.sqrt(2)), (9.54, math.nan)])
def test_a_gain_margin_without_a_value_or_a_frequency_is_not_labelled(tmp_path, monkeypatch, gm_db, wpc):
    """The GM label needs both a finite margin and its crossover frequency (e.g. a result built from measured
    data with an infinite margin at a known crossing): the textbook loop with either one missing has no label."""
    figs = []
    record_figures(monkeypatch, figs)
    r = textbook_result()
    r.gain_margin_db, r.phase_crossover = gm_db, wpc
    bode_figure([r], tmp_path / "bode.png")
    ax_m, ax_p = figs[0].axes
    assert len(ax_m.texts) == 0 and [t.get_text() for t in ax_p.texts] == ["PM 32.6 deg"]


def test_a_crossover_phase_just_beyond_minus_360_is_brought_into_range(tmp_path, monkeypatch):
    """L = 1 / (s + 1)^5, crossover marked where -5 atan w is -360.5 deg (just past -360): the curve is drawn
    360 deg up, so the crossover's phase is -0.5 deg, in (-360, 0]."""
    figs = []
    record_figures(monkeypatch, figs)
    den = np.polymul(np.polymul([1, 2, 1], [1, 2, 1]), [1, 1])
    wgc = math.tan(math.radians(360.5 / 5))
    bode_figure([LoopResult("lag5", control.ss(control.tf([1], den)), None, math.inf, None, -180.5, math.nan, wgc,
                            0.5, math.inf, None, True, -1.0)], tmp_path / "bode.png")
    w = np.logspace(-1, 3, 1500)
    (loop,) = [ln for ln in figs[0].axes[1].get_lines() if len(ln.get_xdata()) > 2]
    assert np.allclose(loop.get_ydata(), 360 - 5 * np.degrees(np.arctan(w)), atol=1e-6)
