"""Resource limits on every input, each with the name its error message gives.

A diagram is data that anyone may hand to quadflow, so every way an input can make the loader, the expression
evaluator or the scheduler use unbounded time or memory is capped. The defaults leave every shipped diagram far
inside them (the largest builds 500 YAML nodes); a user with a bigger model raises one limit for one command with
``quadflow --limit NAME=VALUE ...`` or, in Python, ``quadflow.limits.set(NAME, VALUE)`` / ``with
quadflow.limits.override(NAME=VALUE): ...``.
"""
from __future__ import annotations

from contextlib import contextmanager
from typing import Iterator

DEFAULTS: dict[str, int] = {
    "max_file_bytes": 16 * 1024 * 1024,   # any input file read by path: diagram, subsystem, .fis, data table
    "max_yaml_nodes": 200_000,            # nodes a YAML document builds beyond those written (aliases, merges)
    "max_yaml_depth": 100,                # nesting of YAML mappings and lists
    "max_expression_chars": 10_000,       # the text of one parameter expression
    "max_expression_depth": 100,          # nesting of one expression's syntax tree (operators, calls, brackets)
    "max_rational_digits": 1_000,         # decimal digits of the numerator or denominator of any exact number
    "max_array_elements": 1_000_000,      # total elements of any array an expression builds (not per dimension)
    "max_power_exponent": 1024,           # |exponent| of ** (10**10**10 is refused before it is computed)
    "max_schedule_ticks": 2 ** 62,        # the last tick of a run on its common time base (an int64 counter)
    "max_fis_variables": 100,             # inputs plus outputs of one fuzzy inference system
    "max_fis_mfs": 1_000,                 # membership functions of one FIS variable
    "max_fis_rules": 10_000,              # rules of one FIS
    "max_output_bytes": 2 << 30,          # a run's logged signals, as float64 (each file written is about that)
}

DOCS: dict[str, str] = {
    "max_file_bytes": "size of an input file read by path (diagram, subsystem, .fis, FromData table unpacked)",
    "max_yaml_nodes": "nodes a YAML document's aliases and merges build beyond those written",
    "max_yaml_depth": "nesting depth of YAML mappings and lists",
    "max_expression_chars": "length of one parameter expression",
    "max_expression_depth": "nesting depth of one parameter expression",
    "max_rational_digits": "digits of an exact number's numerator or denominator, at every step",
    "max_array_elements": "total elements of an array an expression builds",
    "max_power_exponent": "absolute value of an exponent of **",
    "max_schedule_ticks": "ticks of the run's common time base (stop / base)",
    "max_fis_variables": "inputs plus outputs of a FIS",
    "max_fis_mfs": "membership functions of one FIS variable",
    "max_fis_rules": "rules of one FIS",
    "max_output_bytes": "bytes of a run's logged signals as float64 (estimated before the run, enforced during it)",
}

_current: dict[str, int] = dict(DEFAULTS)


def get(name: str) -> int:
    """The limit in force."""
    return _current[name]


def set(name: str, value: int) -> None:  # noqa: A001 - the natural name in quadflow.limits.set(...)
    """Change a limit for this process (``name`` one of DEFAULTS; ``value`` a positive integer)."""
    if name not in DEFAULTS:
        raise KeyError(f"unknown limit '{name}' (limits: {', '.join(DEFAULTS)})")
    value = int(value)
    if value <= 0:
        raise ValueError(f"limit {name} must be a positive integer, got {value}")
    if name == "max_schedule_ticks" and value > DEFAULTS[name]:
        raise ValueError(f"limit {name} cannot exceed {DEFAULTS[name]} (the scheduler counts ticks in int64)")
    _current[name] = value


def parse(item: str) -> tuple[str, int]:
    """``"max_file_bytes=64000000"`` (the command line's --limit) as (name, value); ValueError if malformed."""
    name, sep, text = item.partition("=")
    name = name.strip()
    if not sep or name not in DEFAULTS:
        raise ValueError(f"--limit expects NAME=N with NAME one of {', '.join(DEFAULTS)}, got {item!r}")
    try:
        value = int(text.strip().replace("_", ""))
    except ValueError:
        raise ValueError(f"--limit {name}: expected a positive integer, got {text.strip()!r}") from None
    if value <= 0:
        raise ValueError(f"--limit {name}: expected a positive integer, got {value}")
    return name, value


@contextmanager
def override(**values: int) -> Iterator[None]:
    """Change limits within a ``with`` block."""
    saved = dict(_current)
    try:
        for k, v in values.items():
            set(k, v)
        yield
    finally:
        _current.clear()
        _current.update(saved)


def exceeded(name: str, what: str) -> str:
    """The message for a refused input: what is too big, and the limit by name with how to raise it."""
    return f"{what} (limit {name} = {get(name):,}; raise it with --limit {name}=N)"
