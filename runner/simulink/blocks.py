"""The Simulink blocks and their quadflow twins: for each Simulink block (its BlockType, or for a library link the
library block's SourceType), the quadflow block, its parameters from Simulink's and the ports in Simulink's
numbering. Simulink's own defaults (what a file leaves out when a parameter keeps its default) are here too,
under the block defaults a model file gives (BlockParameterDefaults)."""
from __future__ import annotations

from dataclasses import dataclass, field

from .mexpr import split_top


class Untranslatable(Exception):
    """A block with no quadflow form (the reason is the message); it becomes a Placeholder."""


@dataclass
class Translated:
    type: str
    params: dict = field(default_factory=dict)
    inputs: list = field(default_factory=lambda: ["in"])     # quadflow input port per Simulink port 1, 2, ...
    outputs: list = field(default_factory=lambda: ["out"])
    special: dict = field(default_factory=dict)               # "enable"/"trigger"/"reset" -> quadflow port
    aux: list = field(default_factory=list)                   # (suffix, type, params, out port, this input port)
    note: str = ""


#: Simulink's defaults of the parameters this importer reads, where a file may leave them out
SIMULINK_DEFAULTS = {
    "Gain": {"Gain": "1", "Multiplication": "Element-wise(K.*u)", "SampleTime": "-1"},
    "Sum": {"Inputs": "++", "SampleTime": "-1"},
    "Product": {"Inputs": "2", "Multiplication": "Element-wise(.*)", "SampleTime": "-1"},
    "Constant": {"Value": "1", "SampleTime": "inf"},
    "Step": {"Time": "1", "Before": "0", "After": "1", "SampleTime": "0"},
    "SignalGenerator": {"WaveForm": "sine", "TimeSource": "Use simulation time", "Amplitude": "1",
                        "Frequency": "1", "Units": "rad/sec"},
    "Sin": {"SineType": "Time based", "Amplitude": "1", "Bias": "0", "Frequency": "1", "Phase": "0",
            "SampleTime": "0"},
    "Integrator": {"InitialCondition": "0", "InitialConditionSource": "internal", "LimitOutput": "off",
                   "UpperSaturationLimit": "inf", "LowerSaturationLimit": "-inf", "ExternalReset": "none"},
    "SecondOrderIntegrator": {"ICSourceX": "internal", "ICX": "0", "ICSourceDXDT": "internal", "ICDXDT": "0",
                              "LimitX": "off", "LimitDXDT": "off", "ShowOutput": "both", "ExternalReset": "none"},
    "TransferFcn": {"Numerator": "[1]", "Denominator": "[1 1]"},
    "StateSpace": {"A": "1", "B": "1", "C": "1", "D": "1", "X0": "0"},
    "ZeroPole": {"Zeros": "[1]", "Poles": "[0 -1]", "Gain": "[1]"},
    "TransportDelay": {"DelayTime": "1", "InitialOutput": "0", "BufferSize": "1024"},
    "VariableTransportDelay": {"VariableDelayType": "Variable transport delay", "MaximumDelay": "10",
                               "InitialOutput": "0", "MaximumPoints": "1024", "FixedBuffer": "off",
                               "ZeroDelay": "off"},
    "UnitDelay": {"InitialCondition": "0", "SampleTime": "-1"},
    "Delay": {"DelayLength": "2", "InitialCondition": "0", "SampleTime": "-1", "DelayLengthSource": "Dialog",
              "InitialConditionSource": "Dialog", "ExternalReset": "None", "ShowEnablePort": "off"},
    "MultiPortSwitch": {"DataPortOrder": "One-based contiguous", "Inputs": "3", "DataPortIndices": "{1,2,3}",
                        "DataPortForDefault": "Last data port", "SampleTime": "-1"},
    "DataTypeConversion": {"OutDataTypeStr": "Inherit: Inherit via back propagation", "RndMeth": "Zero",
                           "SaturateOnIntegerOverflow": "off", "ConvertRealWorld": "Real World Value (RWV)",
                           "SampleTime": "-1"},
    "InitialCondition": {"Value": "1"},
    "If": {"NumInputs": "1", "IfExpression": "u1 > 0", "ElseIfExpressions": "", "ShowElse": "on"},
    "SwitchCase": {"CaseConditions": "{1}", "ShowDefaultCase": "on"},
    "Merge": {"Inputs": "2", "InitialOutput": "[]"},
    "Assertion": {"Enabled": "on", "StopWhenAssertionFail": "on", "AssertionFailFcn": "", "SampleTime": "-1"},
    "Memory": {"InitialCondition": "0"},
    "ZeroOrderHold": {"SampleTime": "-1"},
    "DiscreteIntegrator": {"gainval": "1.0", "IntegratorMethod": "Integration: Forward Euler",
                           "InitialCondition": "0", "LimitOutput": "off", "UpperSaturationLimit": "inf",
                           "LowerSaturationLimit": "-inf", "SampleTime": "1"},
    "DiscreteTransferFcn": {"Numerator": "[1]", "Denominator": "[1 0.5]", "SampleTime": "1"},
    "DiscreteStateSpace": {"A": "1", "B": "1", "C": "1", "D": "1", "X0": "0", "SampleTime": "1"},
    "DiscreteZeroPole": {"Zeros": "[1]", "Poles": "[0 0.5]", "Gain": "1", "SampleTime": "1"},
    "Saturate": {"UpperLimit": "0.5", "LowerLimit": "-0.5", "SampleTime": "-1"},
    "DeadZone": {"LowerValue": "-0.5", "UpperValue": "0.5", "SampleTime": "-1"},
    "Sqrt": {"Operator": "sqrt", "SampleTime": "-1"},
    "Math": {"Operator": "exp", "SampleTime": "-1"},
    "Trigonometry": {"Operator": "sin", "SampleTime": "-1"},
    "MinMax": {"Function": "min", "Inputs": "1", "SampleTime": "-1"},
    "Bias": {"Bias": "0.0"},
    "RelationalOperator": {"Operator": ">=", "SampleTime": "-1"},
    "Logic": {"Operator": "AND", "Inputs": "2", "SampleTime": "-1"},
    "Switch": {"Criteria": "u2 >= Threshold", "Threshold": "0", "SampleTime": "-1"},
    "Relay": {"OnSwitchValue": "eps", "OffSwitchValue": "eps", "OnOutputValue": "1", "OffOutputValue": "0",
              "SampleTime": "-1"},
    "RateLimiter": {"RisingSlewLimit": "1", "FallingSlewLimit": "-1", "SampleTime": "-1"},
    "Quantizer": {"QuantizationInterval": "0.5", "SampleTime": "-1"},
    "Backlash": {"BacklashWidth": "1", "InitialOutput": "0"},
    "Lookup_n-D": {"NumberOfTableDimensions": "2", "InterpMethod": "Linear point-slope", "ExtrapMethod": "Linear",
                   "SampleTime": "-1"},
    "Lookup": {"InputValues": "[-5:5]", "Table": "tanh([-5:5])", "SampleTime": "-1"},
    "Mux": {"Inputs": "4"},
    "Demux": {"Outputs": "2"},
    "BusCreator": {"Inputs": "2"},
    "Scope": {"NumInputPorts": "1"},
    "DigitalClock": {"SampleTime": "1"},
    "Selector": {"IndexMode": "One-based", "Indices": "[1 3]", "NumberOfDimensions": "1"},
    "ToWorkspace": {"VariableName": "simout"},
    "Goto": {"GotoTag": "A", "TagVisibility": "local"},
    "From": {"GotoTag": "A"},
    "GotoTagVisibility": {"GotoTag": "A"},
    "Inport": {"Port": "1"},
    "Outport": {"Port": "1"},
}

#: library blocks (Reference, by SourceType) and their defaults
LIBRARY_DEFAULTS = {
    "Discrete Derivative": {"gainval": "1.0", "ICPrevScaledInput": "0.0", "SampleTime": "-1"},
    "Compare To Constant": {"relop": "<=", "const": "3.0"},
    "Compare To Zero": {"relop": "<="},
    "PID 1dof": {"Controller": "PID", "Form": "Parallel", "TimeDomain": "Continuous-time", "P": "1", "I": "1",
                 "D": "0", "N": "100", "SampleTime": "-1", "IntegratorMethod": "Forward Euler",
                 "FilterMethod": "Forward Euler", "LimitOutput": "off", "UpperSaturationLimit": "inf",
                 "LowerSaturationLimit": "-inf"},
    "Ramp": {"slope": "1", "start": "0", "InitialOutput": "0"},
    "Wrap To Zero": {"Threshold": "255"},
    "Detect Change": {"vinit": "0.0"}, "Detect Increase": {"vinit": "0.0"}, "Detect Decrease": {"vinit": "0.0"},
    "Detect Rise Positive": {"vinit": "0"}, "Detect Rise Nonnegative": {"vinit": "0"},
    "Detect Fall Negative": {"vinit": "0"}, "Detect Fall Nonpositive": {"vinit": "0"},
    "Counter Limited": {"uplimit": "7", "tsamp": "-1"},
    "Counter Free-Running": {"NumBits": "16", "tsamp": "-1"},
    "Chirp Signal": {"f1": "0.1", "T": "100", "f2": "1"},
    "Repeating Sequence": {"rep_seq_t": "[0 2]", "rep_seq_y": "[0 2]"},
    "Coulomb & Viscous Friction": {"offset": "[1 3 2 0]", "gain": "1"},
}

#: what a library link is, by its SourceType, when the SourceType is not one of LIBRARY_DEFAULTS'
_LIBRARY_ALIASES = {"PID Controller": "PID 1dof", "Discrete PID Controller": "PID 1dof",
                    "Coulomb and Viscous Friction": "Coulomb & Viscous Friction"}

_METHODS = {"Forward Euler": "forward", "Backward Euler": "backward", "Trapezoidal": "trapezoidal"}
_RELOPS = {"==", "~=", "<", "<=", ">=", ">", "!="}


def _n(prefix: str, k: int) -> list[str]:
    return [f"{prefix}{i + 1}" for i in range(k)]


def _signs(text: str, what: str) -> str:
    t = text.strip().replace("|", "")
    if t.isdigit():
        return what * int(t)
    if not t or any(c not in "+-*/" for c in t):
        raise Untranslatable(f"inputs {text!r}: expected a count or a string of signs")
    return t


def _count(c, name: str) -> int:
    v = c.literal(name)
    if isinstance(v, list):
        return len(v)
    if not isinstance(v, (int, float)) or v != int(v) or v < 1:
        raise Untranslatable(f"{name} = {c.raw(name)!r}: expected a positive count or a list of widths")
    return int(v)


def _st(c, t: Translated, name: str = "SampleTime") -> Translated:
    if c.raw(name) is not None:
        t.params["sample_time"] = c.sample_time(name)
    return t


def gain(c):
    mult = c.raw("Multiplication") or ""
    if mult and not mult.startswith("Element-wise") and not mult.startswith("Matrix(K*u)"):
        raise Untranslatable(f"Multiplication {mult!r} (only K.*u and K*u)")
    return _st(c, Translated("Gain", {"gain": c.p("Gain")}))


def sum_(c):
    s = _signs(c.raw("Inputs"), "+")
    if len(s) < 2:
        raise Untranslatable(f"a one-input Sum {c.raw('Inputs')!r} (the sum of a vector's elements)")
    return _st(c, Translated("Sum", {"signs": s}, inputs=_n("in", len(s))))


def product(c):
    mult = c.raw("Multiplication") or "Element-wise(.*)"
    if not mult.startswith("Element-wise"):
        raise Untranslatable(f"Multiplication {mult!r} (only element-wise products)")
    s = _signs(c.raw("Inputs"), "*")
    if len(s) < 2:
        raise Untranslatable(f"a one-input Product {c.raw('Inputs')!r} (the product of a vector's elements)")
    return _st(c, Translated("Product", {"ops": s}, inputs=_n("in", len(s))))


def constant(c):
    t = Translated("Constant", {"value": c.p("Value")}, inputs=[])
    st = (c.raw("SampleTime") or "inf").strip()
    if st not in ("inf", "Inf"):
        t.params["sample_time"] = c.sample_time("SampleTime")
    return t


def step(c):
    return _st(c, Translated("Step", {"time": c.p("Time"), "initial": c.p("Before"), "final": c.p("After")},
                             inputs=[]))


def sine(c):
    if (c.raw("TimeSource") or "Use simulation time") != "Use simulation time":
        raise Untranslatable(f"a Sine Wave Function on an external time signal (TimeSource {c.raw('TimeSource')!r})")
    if (c.raw("SineType") or "Time based") != "Time based":
        raise Untranslatable(f"a sample-based Sine Wave (SineType {c.raw('SineType')!r})")
    return _st(c, Translated("Sine", {"amplitude": c.p("Amplitude"), "bias": c.p("Bias"),
                                      "frequency": c.p("Frequency"), "phase": c.p("Phase")}, inputs=[]))


def signal_generator(c):
    """Signal Generator: sine, square, sawtooth (their edges hit as time events); random is refused (Simulink's own
    random stream cannot be reproduced), as is an external time signal."""
    if (c.raw("TimeSource") or "Use simulation time") != "Use simulation time":
        raise Untranslatable(f"a Signal Generator on an external time signal (TimeSource {c.raw('TimeSource')!r})")
    wave = (c.raw("WaveForm") or "sine").strip()
    if wave == "random":
        raise Untranslatable("WaveForm 'random' (Simulink's own random stream cannot be reproduced; use a "
                             "UniformRandomNumber block between -Amplitude and Amplitude)")
    if wave not in ("sine", "square", "sawtooth"):
        raise Untranslatable(f"WaveForm {wave!r} (expected sine, square, sawtooth)")
    units = (c.raw("Units") or "rad/sec").strip()
    if units not in ("rad/sec", "Hertz"):
        raise Untranslatable(f"Units {units!r} (expected 'rad/sec' or 'Hertz')")
    return Translated("SignalGenerator", {"waveform": wave, "amplitude": c.p("Amplitude"),
                                          "frequency": c.p("Frequency"), "units": units}, inputs=[])


def integrator(c):
    if (c.raw("InitialConditionSource") or "internal") != "internal":
        raise Untranslatable("an external initial condition (InitialConditionSource external)")
    t = Translated("Integrator", {"initial": c.p("InitialCondition")})
    if (c.raw("LimitOutput") or "off") == "on":
        t.params["upper"] = c.p("UpperSaturationLimit")
        t.params["lower"] = c.p("LowerSaturationLimit")
    reset = (c.raw("ExternalReset") or "none").lower()
    if reset != "none":
        if reset not in ("rising", "falling", "either", "level"):
            raise Untranslatable(f"ExternalReset {reset!r}")
        t.params["reset"] = reset
        t.inputs = ["in", "reset"]
    return t


def second_order_integrator(c):
    """Second-Order Integrator (port 1 d2x/dt2; outputs x, dx/dt, or the one ShowOutput shows), without limits."""
    for name in ("ICSourceX", "ICSourceDXDT"):
        if (c.raw(name) or "internal") != "internal":
            raise Untranslatable(f"an external initial condition ({name} {c.raw(name)!r})")
    for name in ("LimitX", "LimitDXDT"):
        if (c.raw(name) or "off") == "on":
            raise Untranslatable(f"{name} 'on' (SecondOrderIntegrator has no limits)")
    if (c.raw("ExternalReset") or "none").lower() != "none":
        raise Untranslatable(f"ExternalReset {c.raw('ExternalReset')!r} (SecondOrderIntegrator has no reset)")
    show = (c.raw("ShowOutput") or "both").strip()
    outputs = {"both": ["x", "dx"], "x": ["x"], "dxdt": ["dx"]}.get(show)
    if outputs is None:
        raise Untranslatable(f"ShowOutput {show!r} (expected both, x, dxdt)")
    return Translated("SecondOrderIntegrator", {"x0": c.p("ICX"), "dx0": c.p("ICDXDT")}, outputs=outputs)


def transfer_fcn(c):
    return Translated("TransferFunction", {"num": c.p("Numerator"), "den": c.p("Denominator")})


def _matrix(c, name):
    v = c.p(name)
    if isinstance(v, (int, float)):
        return [[v]]
    if isinstance(v, list) and v and not isinstance(v[0], list):
        return [v]
    return v


def state_space(c, discrete=False):
    t = Translated("DiscreteStateSpace" if discrete else "StateSpace",
                   {"A": _matrix(c, "A"), "B": _matrix(c, "B"), "C": _matrix(c, "C"), "D": _matrix(c, "D")})
    x0 = c.p("X0" if c.raw("X0") is not None else "InitialCondition")
    if x0 not in (0, 0.0):
        t.params["initial"] = x0 if isinstance(x0, (list, str)) else [x0]
    return _st(c, t) if discrete else t


def zero_pole(c, discrete=False):
    t = Translated("DiscreteZeroPole" if discrete else "ZeroPole",
                   {"zeros": c.p("Zeros"), "poles": c.p("Poles"), "gain": c.scalar("Gain")})
    return _st(c, t) if discrete else t


def transport_delay(c):
    return Translated("TransportDelay", {"delay": c.p("DelayTime"), "initial": c.p("InitialOutput"),
                                         "buffer_size": c.p("BufferSize")})


def variable_transport_delay(c):
    """Variable Time Delay (the Variable Transport Delay block in 'Variable time delay' mode): port 1 u, port 2
    the delay. The 'Variable transport delay' mode (an integral equation of the instantaneous delay) is refused."""
    kind = (c.raw("VariableDelayType") or "Variable transport delay").strip()
    if kind != "Variable time delay":
        raise Untranslatable(f"VariableDelayType {kind!r} (only 'Variable time delay', y = u(t - tau(t)), has a "
                             f"twin: VariableTimeDelay)")
    if (c.raw("ZeroDelay") or "off") == "on":
        raise Untranslatable("ZeroDelay 'on' (VariableTimeDelay has no direct feedthrough of its data input)")
    return Translated("VariableTimeDelay", {"max_delay": c.p("MaximumDelay"), "initial": c.p("InitialOutput"),
                                            "buffer_size": c.p("MaximumPoints"),
                                            "fixed_buffer": (c.raw("FixedBuffer") or "off") == "on"},
                      inputs=["in", "delay"])


def unit_delay(c):
    name = "InitialCondition" if c.raw("InitialCondition") is not None else "X0"
    return _st(c, Translated("UnitDelay", {"initial": c.p(name)}))


def delay(c):
    """Delay: a Unit Delay of DelayLength samples (the length and initial condition from the dialog)."""
    for name, want in (("DelayLengthSource", "Dialog"), ("InitialConditionSource", "Dialog"),
                       ("ExternalReset", "None"), ("ShowEnablePort", "off")):
        if (c.raw(name) or want).strip() != want:
            raise Untranslatable(f"{name} {c.raw(name)!r} (only {want}: quadflow's delay has no such port)")
    n = c.literal("DelayLength")
    if not isinstance(n, (int, float)) or n != int(n) or n < 0:
        raise Untranslatable(f"DelayLength {c.raw('DelayLength')!r}: expected a whole number of samples")
    if n == 0:
        return Translated("Gain", {"gain": 1}, note="a Delay of length 0 passes its input")
    t = unit_delay(c)
    if n > 1:
        t.params["length"] = int(n)
    return t


def multiport_switch(c):
    """Multiport Switch: port 1 the control, then the data ports (and the default port, if additional)."""
    order = (c.raw("DataPortOrder") or "One-based contiguous").strip()
    if (c.raw("zeroidx") or "off").strip() == "on":
        order = "Zero-based contiguous"
    orders = {"One-based contiguous": "one_based", "Zero-based contiguous": "zero_based",
              "Specify indices": "indices"}
    if order not in orders:
        raise Untranslatable(f"DataPortOrder {order!r}")
    params = {"order": orders[order]}
    if order == "Specify indices":
        text = (c.raw("DataPortIndices") or "").strip().strip("{}[]")
        try:
            idx = [int(float(x)) for x in text.replace(",", " ").split()]
        except ValueError:
            raise Untranslatable(f"DataPortIndices {c.raw('DataPortIndices')!r} (only one number per port)") \
                from None
        if not idx:
            raise Untranslatable(f"DataPortIndices {c.raw('DataPortIndices')!r}")
        params["indices"] = idx
        n = len(idx)
    else:
        n = _count(c, "Inputs")
        params["inputs"] = n
    default = (c.raw("DataPortForDefault") or "Last data port").strip()
    if default not in ("Last data port", "Additional data port"):
        raise Untranslatable(f"DataPortForDefault {default!r}")
    extra = default == "Additional data port"
    if extra:
        params["default"] = "additional"
    return _st(c, Translated("MultiportSwitch", params, inputs=["ctrl"] + _n("in", n) + (["default"] if extra else []),
                             note="a control matching no index takes the default port without Simulink's "
                                  "DiagnosticForDefault error" if not extra else ""))


_DTC_TYPES = {"double", "boolean", "int8", "uint8", "int16", "uint16", "int32", "uint32"}
_ROUNDING = {"Zero": "zero", "Nearest": "nearest", "Floor": "floor", "Ceiling": "ceiling", "Round": "round",
             "Convergent": "convergent", "Simplest": "simplest"}


def data_type_conversion(c):
    """Data Type Conversion to double, boolean or an integer type, with its rounding and overflow modes."""
    out = (c.raw("OutDataTypeStr") or "").strip()
    if not out:                                 # releases before OutDataTypeStr: DataType / OutDataTypeMode
        out = (c.raw("OutDataTypeMode") or c.raw("DataType") or "").strip()
    if out.startswith("Inherit"):
        raise Untranslatable(f"OutDataTypeStr {out!r}: the output type is inherited (quadflow's wires are double; "
                             f"give the type)")
    if out not in _DTC_TYPES:
        raise Untranslatable(f"OutDataTypeStr {out!r} (quadflow converts to {', '.join(sorted(_DTC_TYPES))})")
    rnd = (c.raw("RndMeth") or "Zero").strip()
    if rnd not in _ROUNDING:
        raise Untranslatable(f"RndMeth {rnd!r}")
    sat = (c.raw("SaturateOnIntegerOverflow") or "off").strip() == "on"
    return _st(c, Translated("DataTypeConversion", {"data_type": out, "rounding": _ROUNDING[rnd], "saturate": sat}))


def initial_condition(c):
    return Translated("InitialCondition", {"value": c.p("Value")})


def saturation_dynamic(c):
    return Translated("SaturationDynamic", {}, inputs=["up", "u", "lo"])


def memory(c):
    name = "InitialCondition" if c.raw("InitialCondition") is not None else "X0"
    return Translated("Memory", {"initial": c.p(name)})


def discrete_integrator(c):
    method = c.raw("IntegratorMethod") or ""
    kind = method.partition(":")[2].strip() or method
    if method.startswith("Accumulation"):
        raise Untranslatable(f"IntegratorMethod {method!r} (accumulation)")
    if kind not in _METHODS:
        raise Untranslatable(f"IntegratorMethod {method!r}")
    t = Translated("DiscreteIntegrator", {"gain": c.p("gainval"), "method": _METHODS[kind],
                                          "initial": c.p("InitialCondition")})
    if (c.raw("LimitOutput") or "off") == "on":
        t.params["upper"] = c.p("UpperSaturationLimit")
        t.params["lower"] = c.p("LowerSaturationLimit")
    if (c.raw("ExternalReset") or "none") != "none":
        raise Untranslatable("a Discrete-Time Integrator with an external reset")
    return _st(c, t)


def discrete_tf(c):
    return _st(c, Translated("DiscreteTransferFunction", {"num": c.p("Numerator"), "den": c.p("Denominator")}))


def simple(qtype, mapping=(), inputs=("in",), outputs=("out",), st=True):
    def handler(c):
        t = Translated(qtype, {q: c.p(s) for s, q in mapping}, inputs=list(inputs), outputs=list(outputs))
        return _st(c, t) if st else t
    return handler


def choice(qtype, sl_param, table, qparam="function", inputs=("in",), count_inputs=None):
    def handler(c):
        raw = (c.raw(sl_param) or "").strip()
        if raw not in table:
            raise Untranslatable(f"{sl_param} {raw!r} (quadflow's {qtype} has {', '.join(sorted(set(table)))})")
        t = Translated(qtype, {qparam: table[raw]}, inputs=list(inputs))
        return _st(c, t)
    return handler


_MATH = {k: k for k in ("exp", "log", "log10", "square", "sqrt", "reciprocal", "hypot", "pow")}
_TRIG = {k: k for k in ("sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh", "asinh",
                        "acosh", "atanh")}


def math_fn(c):
    op = (c.raw("Operator") or "exp").strip()
    if op not in _MATH:
        raise Untranslatable(f"Math Function {op!r}")
    t = Translated("MathFunction", {"function": op}, inputs=["in1", "in2"] if op in ("hypot", "pow") else ["in"])
    return _st(c, t)


def trig(c):
    op = (c.raw("Operator") or "sin").strip()
    if op not in _TRIG:
        raise Untranslatable(f"Trigonometric Function {op!r}")
    return _st(c, Translated("TrigonometricFunction", {"function": op},
                             inputs=["in1", "in2"] if op == "atan2" else ["in"]))


def minmax(c):
    n = _count(c, "Inputs")
    t = Translated("MinMax", {"function": (c.raw("Function") or "min").strip(), "inputs": n},
                   inputs=_n("in", n))
    return _st(c, t)


def relational(c):
    op = (c.raw("Operator") or ">=").strip()
    if op not in _RELOPS:
        raise Untranslatable(f"Operator {op!r} (quadflow's RelationalOperator has {', '.join(sorted(_RELOPS))})")
    return _st(c, Translated("RelationalOperator", {"operator": op}, inputs=["in1", "in2"]))


def logic(c):
    op = (c.raw("Operator") or "AND").strip()
    if op not in ("AND", "OR", "NAND", "NOR", "XOR", "NXOR", "NOT"):
        raise Untranslatable(f"Logical Operator {op!r}")
    n = 1 if op == "NOT" else _count(c, "Inputs")
    return _st(c, Translated("LogicalOperator", {"operator": op, "inputs": n}, inputs=_n("in", n)))


_CRITERIA = {"u2 >= Threshold": "u2 >= threshold", "u2 > Threshold": "u2 > threshold", "u2 ~= 0": "u2 != 0"}


def switch(c):
    crit = (c.raw("Criteria") or "u2 >= Threshold").strip()
    if crit not in _CRITERIA:
        raise Untranslatable(f"Criteria {crit!r}")
    t = Translated("Switch", {"criterion": _CRITERIA[crit]}, inputs=["in1", "ctrl", "in3"])
    if crit != "u2 ~= 0":
        t.params["threshold"] = c.p("Threshold")
    return _st(c, t)


def lookup_nd(c):
    dims = c.literal("NumberOfTableDimensions")
    interp = {"Linear point-slope": "linear", "Linear": "linear", "Linear Lagrange": "linear_lagrange",
              "Nearest": "nearest", "Flat": "flat"}.get((c.raw("InterpMethod") or "").strip())
    extrap = {"Clip": "clip", "Linear": "linear"}.get((c.raw("ExtrapMethod") or "").strip())
    if interp is None:
        raise Untranslatable(f"InterpMethod {c.raw('InterpMethod')!r}")
    if extrap is None:
        raise Untranslatable(f"ExtrapMethod {c.raw('ExtrapMethod')!r}")
    if (c.raw("DataSpecification") or "Table and breakpoints") != "Table and breakpoints":
        raise Untranslatable(f"DataSpecification {c.raw('DataSpecification')!r} (a Simulink.LookupTable object)")
    common = {"interpolation": interp, "extrapolation": extrap}
    if dims == 1:
        t = Translated("LookupTable1D", {"table": c.p("Table"), "breakpoints": c.p("BreakpointsForDimension1"),
                                         **common})
    elif dims == 2:
        t = Translated("LookupTable2D", {"table": c.p("Table"), "breakpoints1": c.p("BreakpointsForDimension1"),
                                         "breakpoints2": c.p("BreakpointsForDimension2"), **common},
                       inputs=["in1", "in2"])
    elif isinstance(dims, int) and 2 < dims <= 10:
        bps = [c.p(f"BreakpointsForDimension{i + 1}") for i in range(dims)]
        if any(isinstance(b, str) for b in bps):
            bps = "[" + ", ".join(b if isinstance(b, str) else repr(b) for b in bps) + "]"
        t = Translated("LookupTableND", {"table": c.p("Table"), "breakpoints": bps, **common},
                       inputs=_n("in", dims))
    else:
        raise Untranslatable(f"NumberOfTableDimensions {c.raw('NumberOfTableDimensions')!r}")
    return _st(c, t)


def lookup_old(c):
    return _st(c, Translated("LookupTable1D", {"table": c.p("Table" if c.raw("Table") is not None else
                                                            "OutputValues"),
                                               "breakpoints": c.p("InputValues"), "extrapolation": "linear"}))


def mux(c):
    v = c.literal("Inputs")
    n = _count(c, "Inputs")
    return Translated("Mux", {"inputs": v if isinstance(v, list) else n}, inputs=_n("in", n))


def demux(c):
    v = c.literal("Outputs")
    n = _count(c, "Outputs")
    return Translated("Demux", {"outputs": v if isinstance(v, list) else n}, outputs=_n("out", n))


def bus_creator(c):
    n = _count(c, "Inputs") if c.literal("Inputs") is not None else len((c.raw("Inputs") or "").split(","))
    return Translated("Mux", {"inputs": [1] * n}, inputs=_n("in", n),
                      note="a Bus Creator as a Mux: the bus is a vector of its (scalar) elements in order")


def selector(c):
    if (c.raw("NumberOfDimensions") or "1").strip() != "1":
        raise Untranslatable("a Selector over more than one dimension")
    opt = (c.raw("IndexOptions") or "Index vector (dialog)")
    if "dialog" not in opt:
        raise Untranslatable(f"IndexOptions {opt!r} (only an index vector in the dialog)")
    idx = c.literal("Indices")
    if idx is None:
        raise Untranslatable(f"Indices {c.raw('Indices')!r} (only numbers)")
    base = 0 if (c.raw("IndexMode") or "One-based") == "Zero-based" else 1
    idx = [int(i) - base for i in (idx if isinstance(idx, list) else [idx])]
    return _st(c, Translated("Selector", {"indices": idx if len(idx) > 1 else idx[0]}))


def scope(c):
    n = _count(c, "NumInputPorts")
    return Translated("Scope", {"inputs": n}, inputs=_n("in", n), outputs=[])


def to_workspace(c):
    return Translated("Scope", {"inputs": 1}, inputs=["in1"], outputs=[],
                      note=f"logged (Simulink's variable {c.raw('VariableName')!r})")


def display(c):
    return Translated("Scope", {"inputs": 1}, inputs=["in1"], outputs=[], note="a Display as a Scope: logged")


def clock(c):
    return Translated("Clock", {}, inputs=[])


def digital_clock(c):
    return _st(c, Translated("Clock", {}, inputs=[]))


def saturation(c):
    return _st(c, Translated("Saturation", {"upper": c.p("UpperLimit"), "lower": c.p("LowerLimit")}))


# library links, by SourceType
def discrete_derivative(c):
    return _st(c, Translated("DiscreteDerivative", {"gain": c.p("gainval"), "initial": c.p("ICPrevScaledInput")}))


def compare_const(c):
    op = (c.raw("relop") or "<=").strip()
    if op not in _RELOPS:
        raise Untranslatable(f"relop {op!r}")
    return Translated("CompareToConstant", {"operator": op, "constant": c.p("const")})


def compare_zero(c):
    op = (c.raw("relop") or "<=").strip()
    if op not in _RELOPS:
        raise Untranslatable(f"relop {op!r}")
    return Translated("CompareToZero", {"operator": op})


def pid(c):
    ctrl = (c.raw("Controller") or "PID").strip()
    if ctrl not in ("PID", "PI", "PD", "P", "I"):
        raise Untranslatable(f"Controller {ctrl!r}")
    form = (c.raw("Form") or "Parallel").strip().lower()
    if form not in ("parallel", "ideal"):
        raise Untranslatable(f"Form {c.raw('Form')!r}")
    params = {"kp": c.p("P") if "P" in ctrl else 0, "ki": c.p("I") if "I" in ctrl else 0,
              "kd": c.p("D") if "D" in ctrl else 0, "form": form}
    if "D" in ctrl:
        params["n"] = c.p("N")
    discrete = (c.raw("TimeDomain") or "Continuous-time").startswith("Discrete")
    for sl, q in (("IntegratorMethod", "integrator_method"), ("FilterMethod", "filter_method")):
        m = _METHODS.get((c.raw(sl) or "Forward Euler").strip())
        if m is None:
            raise Untranslatable(f"{sl} {c.raw(sl)!r}")
        if discrete:
            params[q] = m
    params["sample_time"] = c.sample_time("SampleTime") if discrete else 0
    if (c.raw("LimitOutput") or "off") == "on":
        params["limits"] = c.pair("LowerSaturationLimit", "UpperSaturationLimit")
    for extra in ("InitialConditionForIntegrator", "InitialConditionForFilter"):
        if (c.raw(extra) or "0").strip() not in ("0", "0.0"):
            raise Untranslatable(f"{extra} {c.raw(extra)!r} (quadflow's PID starts from 0)")
    return Translated("PID", params, inputs=["ref"],
                      aux=[("zero", "Constant", {"value": 0}, "out", "meas")],
                      note="Simulink's PID takes the error e: it drives 'ref', 'meas' is 0")


def ramp(c):
    return Translated("Ramp", {"slope": c.p("slope"), "start_time": c.p("start"), "initial": c.p("InitialOutput")},
                      inputs=[])


def detect(qtype):
    return lambda c: Translated(qtype, {"initial": c.p("vinit")})


def fcn(c):
    """Fcn: its expression (Expr; Expression in newer files) as the Fcn block's, checked as the block checks it."""
    from quadflow.blocks.core.errors import ParameterError
    from quadflow.blocks.general.fcn import parse_expression

    expr = (c.raw("Expr") or c.raw("Expression") or "u").strip()
    try:
        parse_expression(expr)
    except ParameterError as exc:
        raise Untranslatable(f"Fcn expression: {exc.message}") from None
    return _st(c, Translated("Fcn", {"expression": expr}))


def _top_level_split(text: str) -> list[str]:
    """A comma-separated list split at the commas outside brackets (braces too), empty items left out."""
    return [x for x in split_top(text, "([{", ")]}") if x]


def if_block(c):
    """If: NumInputs, IfExpression, ElseIfExpressions (comma-separated), ShowElse; the expressions checked as the
    If block checks them (blocks/general/action.py). Outputs: if, each elseif, else (Simulink's port order)."""
    from quadflow.blocks.core.errors import ParameterError
    from quadflow.blocks.general.action import if_conditions

    n = _count(c, "NumInputs")
    first = " ".join((c.raw("IfExpression") or "u1 > 0").split())
    elseifs = _top_level_split(" ".join((c.raw("ElseIfExpressions") or "").split()))
    try:
        if_conditions([first] + elseifs, n)
    except ParameterError as exc:
        raise Untranslatable(f"If expression: {exc.message}") from None
    show_else = (c.raw("ShowElse") or "on").strip() == "on"
    params = {"inputs": n, "if_expression": first}
    if elseifs:
        params["elseif_expressions"] = elseifs
    if not show_else:
        params["show_else"] = False
    ports = 1 + len(elseifs) + (1 if show_else else 0)
    return Translated("If", params, inputs=_n("u", n), outputs=_n("out", ports),
                      note="action signals change at major steps (Simulink's ZeroCross is not located)")


def switch_case(c):
    """Switch Case: CaseConditions (a cell of integers or integer vectors, ``{1, [2 3], 4:6}``), ShowDefaultCase."""
    text = " ".join((c.raw("CaseConditions") or "{1}").split())
    if not (text.startswith("{") and text.endswith("}")):
        raise Untranslatable(f"CaseConditions {text!r}: expected a cell of case values, e.g. {{1, [2 3]}}")
    cases = []
    for item in _top_level_split(text[1:-1]):
        v = c.tr.value(item, c.so, f"CaseConditions item {item!r}")
        if isinstance(v, str):
            v = c.tr.evaluate(v, c.so)
        vals = v if isinstance(v, list) else [v]
        if v is None or any(isinstance(x, list) or not isinstance(x, (int, float)) or x != int(x) for x in vals):
            raise Untranslatable(f"CaseConditions item {item!r}: expected integers (enumerations do not import)")
        cases.append([int(x) for x in vals])
    if not cases:
        raise Untranslatable(f"CaseConditions {text!r}: no case")
    show_default = (c.raw("ShowDefaultCase") or "on").strip() == "on"
    params = {"cases": cases}
    if not show_default:
        params["show_default"] = False
    return Translated("SwitchCase", params, inputs=["u1"], outputs=_n("out", len(cases) + int(show_default)),
                      note="action signals change at major steps (Simulink's ZeroCross is not located)")


def merge(c):
    """Merge: Inputs, InitialOutput ([] is 0: the action subsystems' held outputs start at 0). The action inputs
    (act<k>) are wired by the translator from the subsystems driving the data inputs."""
    n = _count(c, "Inputs")
    init = c.raw("InitialOutput")
    params = {"inputs": n}
    if init is not None and init.strip() not in ("", "[]"):
        v = c.p("InitialOutput")
        if v not in (0, 0.0):
            params["initial"] = v
    return Translated("Merge", params, inputs=_n("in", n), outputs=["out"])


def counter_limited(c):
    return _st(c, Translated("CounterLimited", {"upper_limit": c.p("uplimit")}, inputs=[]), "tsamp")


def counter_free(c):
    return _st(c, Translated("CounterFreeRunning", {"bits": c.p("NumBits")}, inputs=[]), "tsamp")


def assertion(c):
    """Assertion: Enabled and StopWhenAssertionFail as the block's two switches (blocks/general/run_control.py);
    a callback (AssertionFailFcn, MATLAB code) is not run, and the import says so."""
    t = Translated("Assertion", {"enabled": (c.raw("Enabled") or "on").strip() == "on",
                                 "stop_when_assertion_fails": (c.raw("StopWhenAssertionFail") or "on").strip() == "on"},
                   outputs=[])
    fcn = (c.raw("AssertionFailFcn") or "").strip()
    if fcn:
        t.note = f"its AssertionFailFcn callback ({fcn!r}, MATLAB code) is not run"
    return _st(c, t)


#: Simulink BlockType -> handler
BLOCKS = {
    "Gain": gain, "Sum": sum_, "Product": product, "Constant": constant, "Step": step, "Sin": sine,
    "SignalGenerator": signal_generator,
    "Integrator": integrator, "SecondOrderIntegrator": second_order_integrator, "TransferFcn": transfer_fcn,
    "StateSpace": state_space, "ZeroPole": zero_pole, "TransportDelay": transport_delay,
    "VariableTransportDelay": variable_transport_delay, "Derivative": simple("Derivative", st=False),
    "UnitDelay": unit_delay, "Delay": delay, "Memory": memory,
    "ZeroOrderHold": simple("ZeroOrderHold"),
    "DiscreteIntegrator": discrete_integrator, "DiscreteTransferFcn": discrete_tf,
    "DiscreteStateSpace": lambda c: state_space(c, discrete=True),
    "DiscreteZeroPole": lambda c: zero_pole(c, discrete=True),
    "Saturate": saturation, "DeadZone": simple("DeadZone", (("LowerValue", "lower"), ("UpperValue", "upper"))),
    "Abs": simple("Abs"), "Signum": simple("Sign"), "UnaryMinus": simple("UnaryMinus"),
    "Sqrt": choice("Sqrt", "Operator", {"sqrt": "sqrt", "signedSqrt": "signedSqrt", "rSqrt": "rSqrt"}),
    "Math": math_fn, "Trigonometry": trig, "MinMax": minmax,
    "Bias": simple("Bias", (("Bias", "bias"),), st=False),
    "DotProduct": simple("DotProduct", inputs=("in1", "in2")),
    "RelationalOperator": relational, "Logic": logic, "Switch": switch,
    "Relay": simple("Relay", (("OnSwitchValue", "on_point"), ("OffSwitchValue", "off_point"),
                              ("OnOutputValue", "on_value"), ("OffOutputValue", "off_value"))),
    "RateLimiter": simple("RateLimiter", (("RisingSlewLimit", "rising"), ("FallingSlewLimit", "falling"))),
    "Quantizer": simple("Quantizer", (("QuantizationInterval", "interval"),)),
    "Backlash": simple("Backlash", (("BacklashWidth", "width"), ("InitialOutput", "initial")), st=False),
    "Lookup_n-D": lookup_nd, "Lookup": lookup_old,
    "Mux": mux, "Demux": demux, "BusCreator": bus_creator, "Selector": selector,
    "Scope": scope, "ToWorkspace": to_workspace, "Display": display, "Clock": clock, "DigitalClock": digital_clock,
    "Fcn": fcn, "MultiPortSwitch": multiport_switch, "DataTypeConversion": data_type_conversion,
    "InitialCondition": initial_condition, "If": if_block, "SwitchCase": switch_case, "Merge": merge,
    "Ground": simple("Ground", inputs=(), st=False), "Terminator": simple("Terminator", outputs=(), st=False),
    "Stop": simple("StopSimulation", outputs=(), st=False), "Assertion": assertion,
}

#: library links (BlockType Reference), by SourceType -> handler
LIBRARY = {
    "Discrete Derivative": discrete_derivative, "Compare To Constant": compare_const,
    "Compare To Zero": compare_zero, "PID 1dof": pid, "Ramp": ramp,
    "Wrap To Zero": simple("WrapToZero", (("Threshold", "threshold"),), st=False),
    "Detect Change": detect("DetectChange"), "Detect Increase": detect("DetectIncrease"),
    "Detect Decrease": detect("DetectDecrease"), "Detect Rise Positive": detect("DetectRisePositive"),
    "Detect Rise Nonnegative": detect("DetectRiseNonnegative"),
    "Detect Fall Negative": detect("DetectFallNegative"), "Detect Fall Nonpositive": detect("DetectFallNonpositive"),
    "Counter Limited": counter_limited, "Counter Free-Running": counter_free,
    "Chirp Signal": simple("Chirp", (("f1", "initial_frequency"), ("T", "target_time"), ("f2", "target_frequency")),
                           inputs=(), st=False),
    "Repeating Sequence": simple("RepeatingSequence", (("rep_seq_t", "times"), ("rep_seq_y", "values")),
                                 inputs=(), st=False),
    "Saturation Dynamic": saturation_dynamic,
    "Coulomb & Viscous Friction": simple("CoulombViscousFriction", (("offset", "offset"), ("gain", "gain")),
                                         st=False),
}

#: blocks that only route signals: resolved into wires, never blocks of their own
VIRTUAL = {"Goto", "From", "GotoTagVisibility", "BusToVector", "SignalSpecification", "Inport", "Outport"}


def library_kind(block) -> str:
    """The SourceType of a library link (or the last part of its SourceBlock path)."""
    st = (block.params.get("SourceType") or "").strip()
    if not st:
        st = (block.params.get("SourceBlock") or "").replace("\n", " ").rpartition("/")[2].strip()
    return _LIBRARY_ALIASES.get(st, st)


def what_is(block) -> str:
    """What a block is, in Simulink's words, for the report and placeholders."""
    sf = (block.params.get("SFBlockType") or "").strip()
    if sf:
        return {"MATLAB Function": "a MATLAB Function block", "Chart": "a Stateflow chart",
                "State Transition Table": "a Stateflow state transition table",
                "Truth Table": "a Stateflow truth table"}.get(sf, f"a Stateflow block ({sf})")
    if block.type == "S-Function":
        fn = (block.params.get("FunctionName") or "").strip()
        return f"an S-Function ({fn})" if fn else "an S-Function"
    if block.type == "M-S-Function":
        return f"a MATLAB S-Function ({(block.params.get('FunctionName') or '').strip()})"
    if block.type == "Reference":
        source = " ".join((block.params.get("SourceBlock") or "").split())
        return f"a library block '{library_kind(block)}' ({source})"
    if block.type == "SubSystem" and (block.params.get("MaskType") or "").strip() == "Stateflow":
        return "a Stateflow chart"
    return f"a {block.type} block"
