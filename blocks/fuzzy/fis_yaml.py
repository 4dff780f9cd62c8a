"""The inline YAML mapping of a fuzzy inference system (in a diagram, or a ``.yaml``/``.yml`` file).

The inline mapping (``fis_from_dict`` / ``fis_to_dict``, and ``.yaml``/``.yml`` files)::

    name: supervisor
    type: mamdani              # or sugeno
    and_method: min            # min|prod              (sugeno default prod)
    or_method: max             # max|probor            (sugeno default probor)
    imp_method: min            # min|prod              (ignored by sugeno)
    agg_method: max            # max|sum|probor        (ignored by sugeno)
    defuzz_method: centroid    # centroid|bisector|mom|som|lom, or wtaver|wtsum for sugeno
    inputs:
      - name: pitch_cmd
        range: [-90, 90]
        mfs:                   # in order: the first is MF index 1
          neg_high: [trapmf, [-90, -90, -55, -35]]
          neg_low:  [trapmf, [-55, -35, -5, 5]]
    outputs:
      - name: mode
        range: [0, 1]
        mfs: {extra_stable: [trapmf, [0, 0, 0.3, 0.7]], aerobatic: [trapmf, [0.3, 0.7, 1, 1]]}
    rules:
      - if pitch_cmd is neg_high and disturbance is low then mode is aerobatic
      - if pitch_cmd is not neg_low or roll_cmd is pos_high then mode is aerobatic and config is x (0.5)
      - "1 0 1, 2 0 (1) : 1"          # a MATLAB rule line
      - [1, 0, 1, 2, 0, 1, 1]          # a MATLAB rule-matrix row: inputs, outputs, weight, connection

Rule text: ``if <input> is [not] <mf> {and|or <input> is [not] <mf>} then <output> is [not] <mf>
{and <output> is [not] <mf>} [(<weight>)]``; inputs not named are "don't care", outputs not named are not
acted on; one rule uses either and or or; keywords are case-insensitive, names are not. ``fis_to_dict`` writes
rule text (or MATLAB rule lines where a name is not an identifier or a rule has no condition).
"""
from __future__ import annotations

import numbers
import re
from typing import Any, Mapping

import yaml

from quadflow.blocks.core import limits
from quadflow.blocks.fuzzy.system import FIS, MF, FISError, Rule, Variable, check_methods, check_mf_role, check_rule

from .fis_common import (_DEFAULTS, _METHOD_KEYS, _check_magnitudes, _complained, _num, _rule_line,
                         _rule_text_matlab, _safe)


_TOP_KEYS = ("name", "type") + _METHOD_KEYS + ("inputs", "outputs", "rules")
_VAR_KEYS = ("name", "range", "mfs")
_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_WEIGHT = re.compile(r"\(\s*([^()]*?)\s*\)\s*$")
_KEYWORDS = {"if", "then", "is", "not", "and", "or"}


def load_fis_yaml(text: str, file: str | None = None) -> FIS:
    """A FIS from YAML text holding the inline mapping; errors carry the YAML line."""
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
        lines: dict = {}
        if node is not None:
            _node_lines(node, (), lines, [limits.get("max_yaml_nodes")])
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        raise FISError(_safe(f"YAML syntax error: {getattr(exc, 'problem', None) or exc}"), file=file,
                       line=mark.line + 1 if mark else None) from None
    except RecursionError:
        raise FISError(limits.exceeded("max_yaml_depth", "YAML nested too deeply"), file=file) from None
    return fis_from_dict(data, file=file, lines=lines)


def _node_lines(node, path: tuple, lines: dict, budget: list) -> None:
    budget[0] -= 1      # every node visited, aliases each time they are used: an alias bomb stops here
    if budget[0] < 0:
        raise FISError(limits.exceeded("max_yaml_nodes", "the FIS YAML builds too many nodes"))
    if len(path) > limits.get("max_yaml_depth"):
        raise FISError(limits.exceeded("max_yaml_depth", "YAML nested too deeply"))
    lines.setdefault(path, node.start_mark.line + 1)  # a mapping value keeps the line of its key
    if isinstance(node, yaml.MappingNode):
        for k, v in node.value:
            key = k.value if isinstance(k, yaml.ScalarNode) else None
            lines[path + (key,)] = k.start_mark.line + 1
            _node_lines(v, path + (key,), lines, budget)
    elif isinstance(node, yaml.SequenceNode):
        for i, v in enumerate(node.value):
            _node_lines(v, path + (i,), lines, budget)


def fis_from_dict(d: Mapping, *, file: str | None = None, lines: Mapping | None = None) -> FIS:
    """A FIS from the inline mapping described in the module docstring.

    ``lines`` (optional) maps key paths such as ``("inputs", 0, "mfs", "low")`` to source lines, so that errors
    carry the line of the offending entry; ``file`` names the source in errors."""
    lines = lines or {}

    def err(msg: str, path: tuple) -> FISError:
        line = None
        for n in range(len(path), -1, -1):
            if path[:n] in lines:
                line = lines[path[:n]]
                break
        where = "".join(f"[{p}]" if isinstance(p, int) else (f".{p}" if i else str(p))
                        for i, p in enumerate(path))
        return FISError(_safe(f"{where}: {msg}" if where else msg), file=file, line=line)

    if not isinstance(d, Mapping):
        raise err(f"a FIS mapping is expected (name, type, inputs, outputs, rules), got {type(d).__name__}", ())
    unknown = [k for k in d if k not in _TOP_KEYS]
    if unknown:
        raise err(f"unknown key {unknown[0]!r} (known: {', '.join(_TOP_KEYS)})", (unknown[0],))
    name = d.get("name", "fis")
    if not isinstance(name, str):
        raise err(f"name must be a string, got {name!r}", ("name",))
    ftype = d.get("type", "mamdani")
    if ftype not in _DEFAULTS:
        raise err(f"type must be mamdani or sugeno, got {ftype!r}", ("type",))
    methods = []
    for key, default in zip(_METHOD_KEYS, _DEFAULTS[ftype]):
        v = d.get(key, default)
        if not isinstance(v, str):
            raise err(f"expected a method name, got {v!r}", (key,))
        methods.append(v)
    try:
        check_methods(ftype, *methods)
    except FISError as exc:
        bad = next((k for k, v in zip(_METHOD_KEYS, methods) if v == _complained(exc)), _METHOD_KEYS[0])
        raise err(exc.message, (bad,)) from None

    def variables(key: str, role: str, n_inputs: int) -> list:
        vs = d.get(key)
        if not isinstance(vs, list) or not vs:
            raise err(f"expected a non-empty list of {key} (each with name, range, mfs)", (key,))
        if len(vs) > limits.get("max_fis_variables"):
            raise err(limits.exceeded("max_fis_variables", f"too many {key}"), (key,))
        out = []
        for i, v in enumerate(vs):
            p = (key, i)
            if not isinstance(v, Mapping):
                raise err("expected a mapping with name, range, mfs", p)
            bad = [k for k in v if k not in _VAR_KEYS]
            if bad:
                raise err(f"unknown key {bad[0]!r} (known: {', '.join(_VAR_KEYS)})", p + (bad[0],))
            for k in _VAR_KEYS:
                if k not in v:
                    raise err(f"missing {k!r}", p)
            if not isinstance(v["name"], str):
                raise err(f"name must be a string, got {v['name']!r}", p + ("name",))
            rng = v["range"]
            if not (isinstance(rng, (list, tuple)) and len(rng) == 2 and all(_is_number(x) for x in rng)):
                raise err(f"range must be [lo, hi], got {rng!r}", p + ("range",))
            if not isinstance(v["mfs"], Mapping):
                raise err("mfs must be a mapping {name: [type, [params]]}", p + ("mfs",))
            if len(v["mfs"]) > limits.get("max_fis_mfs"):
                raise err(limits.exceeded("max_fis_mfs", "too many MFs"), p + ("mfs",))
            mfs = []
            for mname, spec in v["mfs"].items():
                q = p + ("mfs", mname)
                if not isinstance(mname, str):
                    raise err(f"MF name must be a string, got {mname!r} (quote it in YAML)", q)
                if not (isinstance(spec, (list, tuple)) and len(spec) == 2 and isinstance(spec[0], str)
                        and isinstance(spec[1], (list, tuple)) and all(_is_number(x) for x in spec[1])):
                    raise err(f"expected [type, [numbers]], got {spec!r}", q)
                try:
                    mf = MF(mname, spec[0], tuple(spec[1]))
                    check_mf_role(v["name"], mf, role, ftype, n_inputs)
                except FISError as exc:
                    raise err(exc.message, q) from None
                mfs.append(mf)
            try:
                var = Variable(v["name"], tuple(rng), tuple(mfs))
                _check_magnitudes(var)
                out.append(var)
            except FISError as exc:
                raise err(exc.message, p) from None
        return out

    inputs = variables("inputs", "input", 0)
    outputs = variables("outputs", "output", len(inputs))
    raw_rules = d.get("rules", [])
    if not isinstance(raw_rules, list):
        raise err("rules must be a list", ("rules",))
    if len(raw_rules) > limits.get("max_fis_rules"):
        raise err(limits.exceeded("max_fis_rules", "too many rules"), ("rules",))
    rules = []
    for i, r in enumerate(raw_rules):
        try:
            if isinstance(r, str) and r.strip().lower().startswith("if "):
                rule = _parse_rule_text(r, inputs, outputs)
            elif isinstance(r, str):
                rule = _rule_line(r.strip(), len(inputs), len(outputs))
            elif isinstance(r, (list, tuple)) and all(_is_number(x) for x in r):
                n_in, n_out = len(inputs), len(outputs)
                if len(r) != n_in + n_out + 2:
                    raise FISError(f"a rule row has {n_in} input, {n_out} output indices, the weight and the "
                                   f"connection ({n_in + n_out + 2} numbers), got {len(r)}")
                rule = Rule(tuple(r[:n_in]), tuple(r[n_in:n_in + n_out]), r[-2], r[-1])
            else:
                raise FISError(f"expected rule text ('if ... then ...'), a MATLAB rule line or a row of "
                               f"numbers, got {r!r}")
            check_rule(rule, inputs, outputs, ftype)
        except FISError as exc:
            raise err(exc.message, ("rules", i)) from None
        rules.append(rule)
    try:
        return FIS(name, tuple(inputs), tuple(outputs), tuple(rules), ftype, *methods)
    except FISError as exc:
        raise err(exc.message, ()) from None


def _is_number(x: Any) -> bool:
    return isinstance(x, numbers.Real) and not isinstance(x, bool)


def _parse_rule_text(text: str, inputs: list, outputs: list) -> Rule:
    """A rule from 'if <var> is [not] <mf> and ... then <var> is [not] <mf> and ... [(weight)]'."""
    body, weight = text.strip(), 1.0
    m = _WEIGHT.search(body)
    if m:
        try:
            weight = float(m.group(1))
        except ValueError:
            raise FISError(f"bad rule weight ({m.group(1)})") from None
        body = body[:m.start()]
    words = body.split()
    low = [w.lower() for w in words]
    if low.count("then") != 1:
        raise FISError(f"a rule needs exactly one 'then': {text!r}")
    t = low.index("then")
    ante_words, cons_words = words[1:t], words[t + 1:]
    if not ante_words:
        raise FISError("a rule needs a condition after 'if' (write a rule that always fires as a MATLAB rule "
                       "line with all input indices 0)")
    ante, connectives = _clauses(ante_words, inputs, "input")
    cons, cons_conn = _clauses(cons_words, outputs, "output")
    if len(set(connectives)) > 1:
        raise FISError("a rule's condition uses either 'and' or 'or', not both")
    if "or" in cons_conn:
        raise FISError("consequents are joined with 'and', not 'or'")
    conn = 2 if connectives and connectives[0] == "or" else 1
    return Rule(tuple(ante), tuple(cons), weight, conn)


def _clauses(words: list, variables: list, role: str) -> tuple:
    """Parse '<var> is [not] <mf> {and|or ...}' into one index per variable, and the connectives used."""
    idx = [0] * len(variables)
    by_name = {v.name: i for i, v in enumerate(variables)}
    connectives = []
    k = 0
    while True:
        if k + 1 >= len(words):
            raise FISError(f"expected '<{role}> is <mf>' at {' '.join(words[k:]) or 'the end'!r}")
        var, is_ = words[k], words[k + 1].lower()
        if is_ != "is":
            raise FISError(f"expected '<{role}> is <mf>', got {' '.join(words[k:k + 3])!r}")
        k += 2
        neg = k < len(words) and words[k].lower() == "not"
        if neg:
            k += 1
        if k >= len(words):
            raise FISError(f"missing MF name after '{var} is'")
        mf = words[k]
        k += 1
        if var not in by_name:
            raise FISError(f"unknown {role} {var!r} (the {role}s: {', '.join(by_name)})")
        i = by_name[var]
        if idx[i]:
            raise FISError(f"{role} '{var}' appears twice in one rule")
        idx[i] = -variables[i].mf_index(mf) if neg else variables[i].mf_index(mf)
        if k == len(words):
            return idx, connectives
        c = words[k].lower()
        if c not in ("and", "or"):
            raise FISError(f"expected 'and' or 'or', got {words[k]!r}")
        connectives.append(c)
        k += 1


def fis_to_dict(fis: FIS, rules: str = "text") -> dict:
    """The inline mapping of a FIS; ``rules`` is "text" (readable rules where possible) or "matlab" (rule lines)."""
    if rules not in ("text", "matlab"):
        raise ValueError(f"rules must be 'text' or 'matlab', got {rules!r}")
    d: dict = {"name": fis.name, "type": fis.type}
    for k in _METHOD_KEYS:
        d[k] = getattr(fis, k)

    def var(v: Variable) -> dict:
        return {"name": v.name, "range": [_plain(v.range[0]), _plain(v.range[1])],
                "mfs": {m.name: [m.type, [_plain(p) for p in m.params]] for m in v.mfs}}

    d["inputs"] = [var(v) for v in fis.inputs]
    d["outputs"] = [var(v) for v in fis.outputs]
    names = [v.name for v in fis.inputs + fis.outputs] + [m.name for v in fis.inputs + fis.outputs for m in v.mfs]
    readable = rules == "text" and all(_IDENT.match(n) and n.lower() not in _KEYWORDS for n in names)
    # rule text cannot say OR for a rule with a single condition (same result, but not the same FIS)
    d["rules"] = [rule_text(fis, r) if readable and sum(map(bool, r.antecedent)) >= (2 if r.connection == 2 else 1)
                  else _rule_text_matlab(r) for r in fis.rules]
    return d


def rule_text(fis: FIS, r: Rule) -> str:
    """A rule as 'if ... then ...' text."""
    def clause(v: Variable, k: int) -> str:
        return f"{v.name} is {'not ' if k < 0 else ''}{v.mfs[abs(k) - 1].name}"

    conn = " and " if r.connection == 1 else " or "
    ante = conn.join(clause(v, k) for v, k in zip(fis.inputs, r.antecedent) if k)
    cons = " and ".join(clause(v, k) for v, k in zip(fis.outputs, r.consequent) if k)
    w = "" if r.weight == 1.0 else f" ({_num(r.weight)})"
    return f"if {ante} then {cons}{w}"


def _plain(x: float) -> int | float:
    return int(x) if x == int(x) and abs(x) < 1e15 else float(x)
