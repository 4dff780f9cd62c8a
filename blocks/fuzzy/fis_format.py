"""Reading and writing MATLAB ``.fis`` files of fuzzy inference systems.

MATLAB ``.fis`` (Fuzzy Logic Toolbox, ``readfis``/``writefis``): sections ``[System]``, ``[Input1]`` ...
``[InputN]``, ``[Output1]`` ... and ``[Rules]``; ``Key=value`` lines (strings quoted ``'...'``, vectors
``[a b c]``); MF lines ``MF1='name':'trimf',[a b c]``; rule lines ``1 0 -2, 1 2 (0.5) : 1`` (input MF indices,
comma, output MF indices, weight in parentheses, colon, connection 1 AND / 2 OR; 0 = don't care, negative =
NOT). Section and key names are case-insensitive; blank lines and lines starting with ``%`` or ``#`` are skipped
when reading (MATLAB's format has no comments, so none are written). NumInputs, NumOutputs, NumMFs and NumRules
are optional when reading, but when present they must match what the file contains. Every problem raises
:class:`FISError` with ``file`` and ``line`` set. Error messages say what was expected and where, and never
repeat the file's own text (a .fis file given by path may be anything), only names that look like names.

Limits (quadflow.limits): the file's size (``max_file_bytes``), inputs plus outputs (``max_fis_variables``),
MFs per variable (``max_fis_mfs``) and rules (``max_fis_rules``), counted while reading so that loading costs
time linear in the file; ranges and MF parameters beyond +-1e300 are refused (the defuzzifier sums thousands of
x * mu products, which would overflow a double to inf).

The inline YAML mapping of the same systems is read and written by ``fis_yaml.py``; what both forms share (the
methods' defaults, the rule line, numbers written exactly, messages that never repeat a file's text) is
``fis_common.py``.
"""
from __future__ import annotations

import os
import re
import stat
from pathlib import Path

import yaml

from quadflow.blocks.core import limits
from quadflow.blocks.fuzzy.system import FIS, MF, FISError, Variable, check_methods, check_mf_role, check_rule

from .fis_common import _DEFAULTS, _check_magnitudes, _complained, _num, _rule_line, _rule_text_matlab, _safe

__all__ = ["FISError", "read_fis", "parse_fis", "format_fis", "write_fis"]

_FIS_KEYS = {"andmethod": 0, "ormethod": 1, "impmethod": 2, "aggmethod": 3, "defuzzmethod": 4}

# ------------------------------------------------------------------------------------------------ .fis read

_SECTION = re.compile(r"^\[\s*([A-Za-z]+)(\d*)\s*\]$")
_MF_KEY = re.compile(r"^mf(\d+)$")
_MF_VALUE = re.compile(r"^'([^']*)'\s*:\s*'([^']*)'\s*,\s*\[([^\]]*)\]$")


def _limit(name: str, n: int, what: str) -> None:
    if n > limits.get(name):
        raise FISError(limits.exceeded(name, what))


class _Section:
    def __init__(self, name: str, line: int):
        self.name, self.line = name, line
        self.keys: dict[str, tuple[str, int]] = {}
        self.rules: list[tuple[str, int]] = []


def _read_regular(path: Path, n: int) -> bytes:
    """At most n bytes of a regular file. A pipe, socket, device or folder is refused before it is opened
    (opening a FIFO waits for a writer, reading a device may never end); the file is opened without blocking
    and checked again, so one swapped in after the first check is refused too."""
    refused = FISError("not a regular file (a pipe, socket, device or folder cannot be a FIS file)", file=str(path))
    if not stat.S_ISREG(os.stat(path).st_mode):
        raise refused
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0))
    with os.fdopen(fd, "rb") as fh:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise refused
        return fh.read(n)


def read_fis(path: str | Path) -> FIS:
    """Read a FIS from a MATLAB ``.fis`` file or from a ``.yaml``/``.yml`` file holding the inline mapping."""
    path = Path(path)
    cap = limits.get("max_file_bytes")
    try:
        data = _read_regular(path, cap + 1)
    except OSError as exc:
        raise FISError(f"cannot read FIS file ({exc.strerror or exc})", file=str(path)) from None
    if len(data) > cap:
        raise FISError(limits.exceeded("max_file_bytes", f"the FIS file is larger than {cap:,} bytes"),
                       file=str(path))
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise FISError("FIS file is not UTF-8 text", file=str(path)) from None
    if path.suffix.lower() in (".yaml", ".yml"):
        from .fis_yaml import load_fis_yaml
        return load_fis_yaml(text, file=str(path))
    return parse_fis(text, file=str(path))


def parse_fis(text: str, file: str | None = None) -> FIS:
    """Parse the text of a MATLAB ``.fis`` file; ``file`` names it in errors."""

    def err(msg: str, line: int | None) -> FISError:
        return FISError(_safe(msg), file=file, line=line)

    sections: dict[str, _Section] = {}
    n_rules = n_vars = 0
    order: list[_Section] = []
    cur: _Section | None = None
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line or line[0] in "%#":
            continue
        m = _SECTION.match(line)
        if m:
            kind, num = m.group(1).lower(), m.group(2)
            if kind not in ("system", "input", "output", "rules") or (bool(num) != (kind in ("input", "output"))):
                raise err("unknown section (expected [System], [InputN], [OutputN] or [Rules])", lineno)
            key = kind + num
            if key in sections:
                raise err(f"section [{_title(key)}] appears twice (first at line {sections[key].line})", lineno)
            if kind in ("input", "output"):
                n_vars += 1
                try:
                    _limit("max_fis_variables", n_vars, "too many [Input]/[Output] sections")
                except FISError as exc:
                    raise err(exc.message, lineno) from None
            cur = sections[key] = _Section(key, lineno)
            order.append(cur)
            continue
        if cur is None:
            raise err("missing section [System]: the file must start with it", lineno)
        if cur.name == "rules":
            n_rules += 1
            if n_rules > limits.get("max_fis_rules"):
                raise err(limits.exceeded("max_fis_rules", "too many rules"), lineno)
            cur.rules.append((line, lineno))
            continue
        if "=" not in line:
            raise err(f"expected Key=value in [{_title(cur.name)}]", lineno)
        k, v = line.split("=", 1)
        k = k.strip().lower()
        if _MF_KEY.match(k) and len(cur.keys) > limits.get("max_fis_mfs") + 8:
            raise err(limits.exceeded("max_fis_mfs", f"too many MFs in [{_title(cur.name)}]"), lineno)
        if k in cur.keys:
            raise err(f"{k} given twice in [{_title(cur.name)}] (first at line {cur.keys[k][1]})", lineno)
        cur.keys[k] = (v.strip(), lineno)

    system = sections.get("system")
    if system is None:
        raise err("missing section [System]", 1)
    name = _text(system, "name", err, default="fis")
    ftype = _text(system, "type", err, default="mamdani").lower()
    if ftype not in _DEFAULTS:
        raise err("Type must be 'mamdani' or 'sugeno'", system.keys["type"][1])
    methods = list(_DEFAULTS[ftype])
    for k, i in _FIS_KEYS.items():
        if k in system.keys:
            methods[i] = _text(system, k, err).lower()
    try:
        check_methods(ftype, *methods)
    except FISError as exc:
        bad = next((k for k, i in _FIS_KEYS.items() if k in system.keys and methods[i] == _complained(exc)), None)
        raise err(exc.message, system.keys[bad][1] if bad else system.line) from None

    counts = {}
    for kind in ("input", "output"):
        present = sorted(int(s.name[len(kind):]) for s in order if s.name.startswith(kind))
        key = f"num{kind}s"
        n = _count(system, key, err) if key in system.keys else (max(present) if present else 0)
        where = system.keys[key][1] if key in system.keys else system.line
        if n > limits.get("max_fis_variables"):
            raise err(limits.exceeded("max_fis_variables", f"Num{kind.title()}s={n} is too many"), where)
        for k in range(1, n + 1):
            if f"{kind}{k}" not in sections:
                raise err(f"missing section [{kind.title()}{k}] (Num{kind.title()}s={n})", where)
        extra = [k for k in present if k > n]
        if extra:
            s = sections[f"{kind}{extra[0]}"]
            raise err(f"section [{kind.title()}{extra[0]}] but Num{kind.title()}s={n}", s.line)
        counts[kind] = n
    if counts["input"] == 0:
        raise err("a FIS needs at least one input (NumInputs=0 or no [Input1] section)", system.line)
    if counts["output"] == 0:
        raise err("a FIS needs at least one output (NumOutputs=0 or no [Output1] section)", system.line)

    inputs = [_variable(sections[f"input{k}"], "input", ftype, counts["input"], err)
              for k in range(1, counts["input"] + 1)]
    outputs = [_variable(sections[f"output{k}"], "output", ftype, counts["input"], err)
               for k in range(1, counts["output"] + 1)]

    rules_sec = sections.get("rules")
    nrules_given = "numrules" in system.keys
    nrules = _count(system, "numrules", err) if nrules_given else None
    if nrules is not None and nrules > limits.get("max_fis_rules"):
        raise err(limits.exceeded("max_fis_rules", f"NumRules={nrules} is too many"), system.keys["numrules"][1])
    rule_lines = rules_sec.rules if rules_sec else []
    if rules_sec is None and nrules:
        raise err(f"missing section [Rules] (NumRules={nrules})", system.keys["numrules"][1])
    if nrules is not None and nrules != len(rule_lines):
        raise err(f"NumRules={nrules} but [Rules] has {len(rule_lines)} rule line(s)", system.keys["numrules"][1])
    rules = []
    for text_, lineno in rule_lines:
        try:
            r = _rule_line(text_, len(inputs), len(outputs))
            check_rule(r, inputs, outputs, ftype)
        except FISError as exc:
            raise err(f"rule {len(rules) + 1}: {exc.message}", lineno) from None
        rules.append(r)
    try:
        return FIS(name, tuple(inputs), tuple(outputs), tuple(rules), ftype, *methods)
    except FISError as exc:
        raise err(exc.message, system.line) from None


def _title(name: str) -> str:
    head = name.rstrip("0123456789")
    return head.title() + name[len(head):]


def _text(sec: _Section, key: str, err, default: str | None = None) -> str:
    if key not in sec.keys:
        if default is None:
            raise err(f"[{_title(sec.name)}] has no {key.title()}= line", sec.line)
        return default
    v, line = sec.keys[key]
    if len(v) >= 2 and v[0] == v[-1] == "'":
        return v[1:-1]
    if "'" in v:
        raise err(f"{key.title()}: badly quoted string", line)
    return v


def _number(tok: str, err, line: int) -> float:
    try:
        x = float(tok)
    except ValueError:
        raise err("bad number", line) from None
    if x != x or x in (float("inf"), float("-inf")):
        raise err("bad number (must be finite)", line)
    return x


def _numbers(text: str, err, line: int) -> list:
    return [_number(t, err, line) for t in re.split(r"[\s,;]+", text.strip()) if t]


def _count(sec: _Section, key: str, err) -> int:
    v, line = sec.keys[key]
    x = _number(v, err, line)
    if x != int(x) or x < 0:
        raise err(f"{key}: expected a non-negative integer", line)
    return int(x)


def _variable(sec: _Section, role: str, ftype: str, n_inputs: int, err) -> Variable:
    name = _text(sec, "name", err)
    if "range" not in sec.keys:
        raise err(f"[{_title(sec.name)}] has no Range=[lo hi] line", sec.line)
    rtext, rline = sec.keys["range"]
    if not (rtext.startswith("[") and rtext.endswith("]")):
        raise err("Range must be [lo hi]", rline)
    rng = _numbers(rtext[1:-1], err, rline)
    if len(rng) != 2:
        raise err("Range must be two numbers [lo hi]", rline)
    mf_keys = sorted((int(m.group(1)), k) for k in sec.keys if (m := _MF_KEY.match(k)))
    for want, (k, key) in enumerate(mf_keys, 1):
        if k != want:
            raise err(f"MF{k} without MF{want} in [{_title(sec.name)}]", sec.keys[key][1])
    if len(mf_keys) > limits.get("max_fis_mfs"):
        raise err(limits.exceeded("max_fis_mfs", f"too many MFs in [{_title(sec.name)}]"), sec.line)
    if "nummfs" in sec.keys:
        n = _count(sec, "nummfs", err)
        if n != len(mf_keys):
            raise err(f"NumMFs={n} but [{_title(sec.name)}] has {len(mf_keys)} MF line(s)", sec.keys["nummfs"][1])
    mfs = []
    for _, key in mf_keys:
        v, line = sec.keys[key]
        m = _MF_VALUE.match(v)
        if not m:
            raise err(f"{key.upper()}: expected 'name':'type',[params]", line)
        try:
            mf = MF(m.group(1), m.group(2).strip().lower(), tuple(_numbers(m.group(3), err, line)))
            check_mf_role(name, mf, role, ftype, n_inputs)
        except FISError as exc:
            raise err(exc.message, line) from None
        mfs.append(mf)
    try:
        var = Variable(name, tuple(rng), tuple(mfs))
        _check_magnitudes(var)
        return var
    except FISError as exc:
        raise err(exc.message, rline if "range" in exc.message else sec.line) from None


# ----------------------------------------------------------------------------------------------- .fis write


def _quoted(s: str, what: str) -> str:
    if "'" in s or "\n" in s:
        raise FISError(f"{what} {s!r} cannot be written to a .fis file (contains a quote or a newline)")
    return f"'{s}'"


def format_fis(fis: FIS) -> str:
    """The MATLAB ``.fis`` text of a FIS (Version 2.0 layout, as writefis writes it)."""
    out = ["[System]", f"Name={_quoted(fis.name, 'name')}", f"Type='{fis.type}'", "Version=2.0",
           f"NumInputs={len(fis.inputs)}", f"NumOutputs={len(fis.outputs)}", f"NumRules={len(fis.rules)}",
           f"AndMethod='{fis.and_method}'", f"OrMethod='{fis.or_method}'", f"ImpMethod='{fis.imp_method}'",
           f"AggMethod='{fis.agg_method}'", f"DefuzzMethod='{fis.defuzz_method}'"]
    for kind, vars_ in (("Input", fis.inputs), ("Output", fis.outputs)):
        for k, v in enumerate(vars_, 1):
            out += ["", f"[{kind}{k}]", f"Name={_quoted(v.name, 'variable name')}",
                    f"Range=[{_num(v.range[0])} {_num(v.range[1])}]", f"NumMFs={len(v.mfs)}"]
            out += [f"MF{j}={_quoted(m.name, 'MF name')}:'{m.type}',[{' '.join(map(_num, m.params))}]"
                    for j, m in enumerate(v.mfs, 1)]
    out += ["", "[Rules]"]
    out += [_rule_text_matlab(r) for r in fis.rules]
    return "\n".join(out) + "\n"


def write_fis(fis: FIS, path: str | Path) -> Path:
    """Write a FIS to ``path``: MATLAB ``.fis`` text, or the inline mapping if the suffix is .yaml/.yml."""
    path = Path(path)
    if path.suffix.lower() in (".yaml", ".yml"):
        from .fis_yaml import fis_to_dict
        text = yaml.safe_dump(fis_to_dict(fis), sort_keys=False, default_flow_style=None, width=120)
    else:
        text = format_fis(fis)
    path.write_text(text, encoding="utf-8")
    return path

