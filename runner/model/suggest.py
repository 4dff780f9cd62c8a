"""'Did you mean' suggestions, shared by every error that names an unknown word (block types, parameters,
ports, signals, sections, metric kinds, solver settings, command-line names, FIS inputs).

The nearest valid names of a word, in this order of closeness, compared without case:

1. the same word in another case (``pid`` -> ``PID``): the answer alone, with a note that names are
   case-sensitive;
2. prefixes and abbreviations: a candidate the word starts with or that starts with the word (``measurement`` ->
   ``meas``, ``out`` -> ``output``), or whose letters the word keeps in order from the same first letter
   (``msmt`` -> ``measurement``), for words of two letters or more;
3. near-misses: at most one typing slip for a word of up to four letters, two for longer ones (a letter added,
   dropped, changed or two swapped: ``kpp`` -> ``kp``, ``Intergator`` -> ``Integrator``);
4. difflib's similarity ratio above ``cutoff``.

A dotted name (``pid.meas``) is compared as a whole and, when its first part is right, by its last part among the
candidates that share the first part."""
from __future__ import annotations

import difflib
from typing import Iterable


def _slips(a: str, b: str, limit: int) -> int:
    """Optimal string alignment distance of a and b (insert, delete, substitute, swap), or limit + 1 if more."""
    if abs(len(a) - len(b)) > limit:
        return limit + 1
    prev2: list[int] = []
    prev = list(range(len(b) + 1))
    for i in range(1, len(a) + 1):
        cur = [i] + [0] * len(b)
        for j in range(1, len(b) + 1):
            cost = 0 if a[i - 1] == b[j - 1] else 1
            cur[j] = min(prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + cost)
            if i > 1 and j > 1 and a[i - 1] == b[j - 2] and a[i - 2] == b[j - 1]:
                cur[j] = min(cur[j], prev2[j - 2] + 1)
        if min(cur) > limit:
            return limit + 1
        prev2, prev = prev, cur
    return prev[-1]


def _abbreviates(short: str, long: str) -> bool:
    """``short`` keeps letters of ``long`` in order, starting with its first letter (msmt, measurement)."""
    if len(short) < 2 or len(short) >= len(long) or short[0] != long[0]:
        return False
    it = iter(long)
    return all(ch in it for ch in short)


def nearest(word: str, candidates: Iterable[str], n: int = 3, cutoff: float = 0.6) -> list[str]:
    """Up to ``n`` candidates close to ``word`` (module doc: case, prefix or abbreviation, slips, difflib)."""
    cands = list(dict.fromkeys(str(c) for c in candidates))
    word = str(word)
    low = word.lower()
    cands = [c for c in cands if c != word]
    same_case = [c for c in cands if c.lower() == low]
    if same_case:             # only the case differs: that is the answer, nothing else is as close
        return same_case[:n]
    ranked: list[tuple[tuple, str]] = []
    limit = 1 if len(low) <= 4 else 2
    for c in cands:
        cl = c.lower()
        if len(low) >= 2 and len(cl) >= 2 and (cl.startswith(low) or low.startswith(cl)):
            ranked.append(((1, abs(len(cl) - len(low))), c))
        elif _abbreviates(low, cl) or _abbreviates(cl, low):
            ranked.append(((2, abs(len(cl) - len(low))), c))
        else:
            d = _slips(low, cl, limit)
            if d <= limit and d < max(len(low), len(cl)):
                ranked.append(((3, d), c))
    taken = {c for _, c in ranked}
    rest = [c for c in cands if c not in taken]
    by_lower: dict[str, list[str]] = {}
    for c in rest:
        by_lower.setdefault(c.lower(), []).append(c)
    close = [c for m in difflib.get_close_matches(low, list(by_lower), n=n, cutoff=cutoff) for c in by_lower[m]]
    ranked.sort(key=lambda r: r[0])
    out = [c for _, c in ranked] + close
    if not out and "." in word:       # block.port: the port among the same block's names
        head, _, tail = word.rpartition(".")
        same = {c.rpartition(".")[2]: c for c in cands if c.rpartition(".")[0] == head}
        out = [same[t] for t in nearest(tail, list(same), n, cutoff)]
    return out[:n]


def did_you_mean(word: str, candidates: Iterable[str], n: int = 3, cutoff: float = 0.6, sep: str = "; ") -> str:
    """``"; did you mean PID?"`` (with a note when only the case differs), or ``""`` when nothing is close."""
    near = nearest(word, candidates, n, cutoff)
    if not near:
        return ""
    case_only = near[0].lower() == str(word).lower()
    note = " (names are case-sensitive)" if case_only else ""
    return f"{sep}did you mean {', '.join(near)}?{note}"


def unknown_section(key: str, value, sections: Iterable[str]) -> str:
    """The message for an unknown top-level key: a block written at the top level is explained as such."""
    if isinstance(value, dict) and "type" in value:
        return (f"'{key}' looks like a block (it has a 'type') but it is written at the top level; blocks go "
                f"inside the 'blocks:' section, indented under it")
    if isinstance(key, str) and "->" in key:
        return f"'{key}' looks like a connection; connections go in the 'connections:' list"
    near = nearest(str(key), sections, n=1)
    hint = f" (did you mean '{near[0]}'?)" if near else ""
    return f"unknown section '{key}'{hint}; expected one of {', '.join(sorted(sections))}"
