"""The Signal Generator, Second-Order Integrator and Variable Transport Delay ('Variable time delay' mode)
imported from .mdl and .slx files (tests/simulink/sl_models.generators_model) and run, against the values worked
by hand: the square's integral, the sawtooth A (2 frac(f t) - 1), x = 1 - 2 t + 3 t^2 / 2, dx = -2 + 3 t, and
t - 0.3 after the delay; the variants without a twin refused naming their parameter."""
from __future__ import annotations

import numpy as np
import pytest

import quadflow
from quadflow.runner.simulink.importer import import_simulink

import sl_models as M

FORMATS = [("slx", "one"), ("slx", "split"), ("mdl", "names"), ("mdl", "sid")]



@pytest.mark.parametrize("fmt,layout", FORMATS)
def test_signal_generator_second_order_integrator_and_variable_time_delay_import_and_run(tmp_path, fmt, layout):
    result = import_simulink(M.write_model(M.generators_model(), tmp_path, fmt, layout), tmp_path / "out")
    why = {p: r for p, _, r in result.refused}
    assert set(why) == {"generators/Noise", "generators/Bounded", "generators/Pipe"}
    assert "WaveForm 'random'" in why["generators/Noise"] and "UniformRandomNumber" in why["generators/Noise"]
    assert "LimitX 'on'" in why["generators/Bounded"]
    assert "VariableDelayType 'Variable transport delay'" in why["generators/Pipe"]
    text = result.diagram.read_text()
    assert "Square: {type: SignalGenerator, waveform: square, amplitude: 2, frequency: 1, units: Hertz" in text
    assert "Fall: {type: SecondOrderIntegrator, x0: 1, dx0: -2" in text
    assert "Late: {type: VariableTimeDelay, max_delay: 1, initial: -1, buffer_size: 256, fixed_buffer: false" \
        in text
    # the same model without the variants imports whole and runs (the refused ones: test_simulink_import.py
    # shows check refusing placeholders)
    result = import_simulink(M.write_model(M.generators_model(variants=False), tmp_path, fmt, layout), tmp_path / "run")
    assert result.refused == []
    res = quadflow.simulate(result.diagram)
    assert res.status == "completed", res.error
    t = res.time
    k = np.floor(2 * t + 1e-9)
    np.testing.assert_array_equal(res["sq.in1"], np.where(k % 2 == 0, 2.0, -2.0))
    np.testing.assert_allclose(res["isq.in1"], np.where(k % 2 == 0, 2 * (t - k / 2), 1 - 2 * (t - k / 2)),
                               rtol=0, atol=1e-12)
    frac = 0.5 * t - np.floor(0.5 * t + 1e-9)
    np.testing.assert_allclose(res["saw.in1"], 2 * frac - 1, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res["x.in1"], 1 - 2 * t + 1.5 * t ** 2, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res["dx.in1"], -2 + 3 * t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res["late.in1"], np.where(t > 0.3 + 1e-9, t - 0.3, -1.0), rtol=0, atol=1e-12)
