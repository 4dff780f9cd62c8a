"""User text in generated C: the one gate it passes through.

Generated C (the compiled plan, the kernels, an exported FMU's sources) names its model and blocks in comments
and string literals for whoever reads the code. A diagram's name, a block's name, an FMU description, a unit or
a doc string is user text, and text pasted into C can end a comment (``*/``), start a preprocessor line
(``#include``), continue a line (a backslash), form a trigraph (``??/``) or end a string. So user text reaches C
only through these functions, which keep a fixed alphabet (letters, digits and a few punctuation marks that
mean nothing to the C lexer inside a comment or a string) and replace everything else by ``_``.
"""
from __future__ import annotations

import re

# Inside /* */ and "...": no '*' or '/' (comment ends and starts), no '\\' (escapes, line splices), no '?'
# (trigraphs), no quotes (string ends), no '%' (a printf format), no '#' (a reader's grep for directives should
# find only real ones), no control characters or NUL (newlines end a // comment and a string).
_UNSAFE = re.compile(r"[^A-Za-z0-9 _.,:;=+\-()\[\]<>@&|^~!{}$]")
_IDENTIFIER = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def c_comment_text(text: object, limit: int = 120) -> str:
    """``text`` made safe to stand inside a C ``/* ... */`` comment or a string literal: the fixed alphabet
    above, every other character replaced by ``_``, at most ``limit`` characters."""
    s = _UNSAFE.sub("_", str(text))
    return s if len(s) <= limit else s[: limit - 3] + "..."


def c_string_literal(text: object, limit: int = 200) -> str:
    """A C string literal (quotes included) holding ``text`` restricted to the same alphabet."""
    return '"' + c_comment_text(text, limit) + '"'


def is_c_identifier(name: object) -> bool:
    """Whether ``name`` is a plain C identifier (ASCII letters, digits, underscores; not starting with a digit)."""
    return isinstance(name, str) and bool(_IDENTIFIER.match(name))


__all__ = ["c_comment_text", "c_string_literal", "is_c_identifier"]
