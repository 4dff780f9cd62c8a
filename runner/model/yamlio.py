"""Safe YAML loading that remembers the line of every mapping key, list item and string.

Mappings load as :class:`YMap` (a dict with ``line`` and ``key_line(k)``), sequences as :class:`YList` (a list with
``line`` and ``item_line(i)``), strings as :class:`YStr` (a str with ``line``). Only YAML's standard scalar,
mapping and sequence tags are accepted: any other tag (``!custom``, ``!!python/...``, ``!!binary``, ``!!set``, a
timestamp) is refused with its line, never dropped. Duplicate keys are an error (plain PyYAML silently keeps the
last one). Limits (quadflow.limits): the file's size, the nodes a document builds beyond those written in it (each
use of an alias, or a ``<<`` merge, counts the nodes it copies: an "alias bomb" is refused after ``max_yaml_nodes``
extra nodes, not expanded; a plain document as big as the file limit allows is never refused by it), the nesting
depth, and the digits of an integer.
"""
from __future__ import annotations

import contextlib
import hashlib
import os
import stat
from pathlib import Path
from typing import Any, Iterator

import yaml

from quadflow.blocks.core import limits
from quadflow.blocks.core.errors import DiagramError

_STANDARD_TAGS = {f"tag:yaml.org,2002:{t}" for t in ("str", "int", "float", "bool", "null", "map", "seq")}
_STR_TAG = "tag:yaml.org,2002:str"


class YStr(str):
    """A string that remembers its line (1-based)."""

    line: int | None = None


class YMap(dict):
    """A mapping that remembers its own line and the line of each key."""

    line: int | None = None

    def __init__(self, *a, **kw):
        super().__init__(*a, **kw)
        self.key_lines: dict[Any, int] = {}

    def key_line(self, key: Any) -> int | None:
        return self.key_lines.get(key, self.line)


class YList(list):
    """A list that remembers its own line and the line of each item."""

    line: int | None = None

    def __init__(self, *a):
        super().__init__(*a)
        self.item_lines: list[int] = []

    def item_line(self, i: int) -> int | None:
        return self.item_lines[i] if i < len(self.item_lines) else self.line


class _Loader(yaml.SafeLoader):
    pass


class _Budget:
    """Counts the nodes built for one document (aliases included, each time they are used): at most the
    ``written`` nodes of the document plus ``max_yaml_nodes``."""

    def __init__(self, written: int):
        self.nodes = 0
        self.max_nodes = written + limits.get("max_yaml_nodes")
        self.max_depth = limits.get("max_yaml_depth")


def _written_nodes(root: yaml.Node) -> int:
    """The distinct nodes of a composed document (an alias is the node it names, not a copy)."""
    seen: set[int] = set()
    pending = [root]
    while pending:
        node = pending.pop()
        if id(node) in seen:
            continue
        seen.add(id(node))
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                pending.append(k)
                pending.append(v)
        elif isinstance(node, yaml.SequenceNode):
            pending.extend(node.value)
    return len(seen)


#: libyaml's parser when PyYAML has it (about 10x faster on big diagrams); the nodes are composed from its
#: events by _compose_events (libyaml's own composer recurses in C and crashes on very deep nesting), and
#: errors are reported by the Python parser, whose wording plain_yaml_error knows
try:
    from yaml.cyaml import CParser as _CParser
except ImportError:            # PyYAML built without libyaml
    _CParser = None


class _Unusual(Exception):
    """Something the fast path leaves to the Python parser (which words the error)."""


def _compose_events(text: str, file: str) -> tuple[yaml.Node | None, int]:
    """The document's node graph from libyaml's events, built without recursion, and the number of nodes
    written in it; nesting deeper than ``max_yaml_depth`` is refused here (before anything recursive sees it)."""
    parser = _CParser(text)
    resolver = _Loader("")          # only its tag resolution is used
    max_depth = limits.get("max_yaml_depth")
    anchors: dict[str, yaml.Node] = {}
    stack: list[tuple[yaml.Node, list]] = []      # open collections and their items so far
    root = None
    written = 0
    seen_document = False
    try:
        while True:
            ev = parser.get_event()
            kind = ev.__class__
            if kind is yaml.ScalarEvent:
                tag = ev.tag
                if tag is None or tag == "!":
                    tag = resolver.resolve(yaml.ScalarNode, ev.value, ev.implicit)
                node = yaml.ScalarNode(tag, ev.value, ev.start_mark, ev.end_mark, style=ev.style)
                written += 1
            elif kind is yaml.MappingStartEvent or kind is yaml.SequenceStartEvent:
                mapping = kind is yaml.MappingStartEvent
                cls = yaml.MappingNode if mapping else yaml.SequenceNode
                tag = ev.tag
                if tag is None or tag == "!":
                    tag = resolver.resolve(cls, None, ev.implicit)
                node = cls(tag, [], ev.start_mark, None, flow_style=ev.flow_style)
                written += 1
                if ev.anchor is not None:
                    if ev.anchor in anchors:
                        raise _Unusual
                    anchors[ev.anchor] = node
                if len(stack) > max_depth:
                    raise DiagramError(limits.exceeded("max_yaml_depth", "YAML mappings and lists nested too "
                                                       "deeply"), file=file, line=ev.start_mark.line + 1)
                stack.append((node, []))
                continue
            elif kind is yaml.MappingEndEvent or kind is yaml.SequenceEndEvent:
                node, items = stack.pop()
                node.end_mark = ev.end_mark
                node.value = list(zip(items[0::2], items[1::2])) if kind is yaml.MappingEndEvent else items
            elif kind is yaml.AliasEvent:
                if ev.anchor not in anchors:
                    raise _Unusual
                node = anchors[ev.anchor]
            elif kind is yaml.DocumentStartEvent:
                if seen_document:
                    raise _Unusual          # a second document: the Python parser says so
                seen_document = True
                continue
            elif kind is yaml.StreamEndEvent:
                return root, written
            else:                           # stream start, document end
                continue
            if kind is yaml.ScalarEvent and ev.anchor is not None:     # (a collection's at its start)
                if ev.anchor in anchors:
                    raise _Unusual
                anchors[ev.anchor] = node
            if stack:
                stack[-1][1].append(node)
            else:
                root = node
    finally:
        parser.dispose()


def _construct(loader: _Loader, node: yaml.Node, file: str, budget: _Budget, depth: int = 0) -> Any:
    line = node.start_mark.line + 1
    budget.nodes += 1
    if budget.nodes > budget.max_nodes:
        raise DiagramError(limits.exceeded("max_yaml_nodes", "the YAML document's aliases or merges build too "
                                           "many nodes beyond those written (each use counts again)"),
                           file=file, line=line)
    if depth > budget.max_depth:
        raise DiagramError(limits.exceeded("max_yaml_depth", "YAML mappings and lists nested too deeply"),
                           file=file, line=line)
    if node.tag not in _STANDARD_TAGS:
        raise DiagramError(f"YAML tag {node.tag!r} is not part of the diagram format (only plain mappings, "
                           f"lists, strings, numbers, booleans and null)", file=file, line=line)
    if isinstance(node, yaml.MappingNode):
        loader.flatten_mapping(node)
        out = YMap()
        out.line = line
        for knode, vnode in node.value:
            key = _construct(loader, knode, file, budget, depth + 1)
            if isinstance(key, (YMap, YList)):
                raise DiagramError("a mapping key must be a plain value", file=file,
                                   line=knode.start_mark.line + 1)
            if key in out:
                raise DiagramError(f"duplicate key '{key}' (first at line {out.key_lines[key]})",
                                   file=file, line=knode.start_mark.line + 1)
            out[key] = _construct(loader, vnode, file, budget, depth + 1)
            out.key_lines[key] = knode.start_mark.line + 1
        return out
    if isinstance(node, yaml.SequenceNode):
        out = YList()
        out.line = line
        for item in node.value:
            out.append(_construct(loader, item, file, budget, depth + 1))
            out.item_lines.append(item.start_mark.line + 1)
        return out
    if node.tag == "tag:yaml.org,2002:int":
        digits = len(node.value.lstrip("+-0").replace("_", ""))
        if digits > limits.get("max_rational_digits"):
            raise DiagramError(limits.exceeded("max_rational_digits", f"an integer of {digits} digits"),
                               file=file, line=line)
    try:    # a string is its scalar's text (what SafeLoader's str constructor returns), without its bookkeeping
        value = node.value if node.tag == _STR_TAG else loader.construct_object(node, deep=True)
    except ValueError as exc:
        raise DiagramError(f"invalid YAML value: {exc}", file=file, line=line) from None
    if isinstance(value, str):
        s = YStr(value)
        s.line = line
        return s
    if value is not None and not isinstance(value, (bool, int, float)):
        raise DiagramError(f"unsupported YAML value {value!r} (expected a number, string, list or mapping)",
                           file=file, line=line)
    return value


def load_yaml_text(text: str, file: str = "<string>") -> Any:
    """Parse YAML text into YMap/YList/YStr values; YAML syntax errors become DiagramError with the line."""
    if _CParser is not None:
        try:
            root, written = _compose_events(text, file)
            if root is not None:
                return _construct(_Loader(""), root, file, _Budget(written))
        except (yaml.YAMLError, _Unusual, RecursionError):
            pass        # parsed again below for the error message
    try:
        loader = _Loader(text)
        try:
            root = loader.get_single_node()
            if root is None:
                raise DiagramError("the file is empty", file=file, line=1)
            return _construct(loader, root, file, _Budget(_written_nodes(root)))
        finally:
            loader.dispose()
    except yaml.MarkedYAMLError as exc:
        message, line = plain_yaml_error(exc, text)
        raise DiagramError(f"invalid YAML: {message}", file=file, line=line) from None
    except yaml.reader.ReaderError as exc:        # a character YAML does not allow, at a character position
        line = text.count("\n", 0, exc.position) + 1
        raise DiagramError(f"invalid YAML: character #x{exc.character:04x} is not allowed in YAML text"
                           if isinstance(exc.character, int) else f"invalid YAML: {exc.reason}",
                           file=file, line=line) from None
    except yaml.YAMLError as exc:
        raise DiagramError(f"invalid YAML: {str(exc).splitlines()[0]}", file=file) from None
    except RecursionError:
        raise DiagramError(limits.exceeded("max_yaml_depth", "YAML mappings and lists nested too deeply"),
                           file=file) from None


def read_input_file(path: Path, error=DiagramError) -> str:
    """The UTF-8 text of an input file, refused (with ``error``) past ``max_file_bytes``: a device or a pipe
    that never ends is read only that far."""
    limit = limits.get("max_file_bytes")
    try:
        st = os.stat(path)
        if stat.S_ISDIR(st.st_mode):
            raise IsADirectoryError
        if not stat.S_ISREG(st.st_mode):         # a pipe or a device: opening it may wait forever
            raise error(f"{path} is not a regular file (a pipe, socket or device); give a file")
        with open(path, "rb") as fh:
            data = fh.read(limit + 1)
    except FileNotFoundError:
        raise error(f"file not found: {path}") from None
    except IsADirectoryError:
        raise error(f"{path} is a folder, not a file") from None
    except OSError as exc:
        raise error(f"cannot read {path}: {exc.strerror or exc}") from None
    if len(data) > limit:
        raise error(limits.exceeded("max_file_bytes", f"{path} is larger than {limit:,} bytes"))
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{path} is not UTF-8 text (byte {exc.start})") from None


def plain_yaml_error(exc: yaml.MarkedYAMLError, text: str) -> tuple[str, int | None]:
    """PyYAML's parser wording rewritten in plain words, with the line to look at (1-based)."""
    problem, context = exc.problem or "", exc.context or ""
    at = exc.problem_mark.line + 1 if exc.problem_mark else None
    opened = exc.context_mark.line + 1 if exc.context_mark else None
    lines = text.splitlines()

    def shown(n):
        return f" ({lines[n - 1].strip()!r})" if n and 0 < n <= len(lines) and lines[n - 1].strip() else ""

    if "<block mapping start>" in problem or ("<block end>" in problem and "found '?'" in problem):
        return (f"this line is indented differently from the lines above it{shown(at)}: the keys of one "
                f"mapping line up exactly (indent with spaces)"), at
    if "<block sequence start>" in problem:
        return (f"this list item is indented differently from the items above it{shown(at)}: the '-' of "
                f"every item lines up"), at
    if "<block end>" in problem:
        return f"this line does not fit the structure above it{shown(at)}: check its indentation", at
    if "'\\t'" in problem:
        return "this line has a tab character: YAML indents with spaces only", at
    if "cannot start any token" in problem:
        char = problem.split("'")[1] if problem.count("'") >= 2 else "?"
        return f"a value cannot start with {char!r}{shown(at)}: put the value in quotes", at
    if "mapping values are not allowed" in problem:
        return (f"an unexpected ':' on this line{shown(at)}: a value that contains ': ' must be quoted, or "
                f"the line is indented under a value"), at
    if "could not find expected ':'" in problem:
        line = opened or at
        return f"this line is not 'key: value'{shown(line)}: a ':' is missing, or it is indented wrongly", line
    if "flow mapping" in context:
        return (f"the {{...}} mapping opened on this line is not closed with '}}' or misses a comma "
                f"(noticed on line {at})"), opened
    if "flow sequence" in context:
        return (f"the [...] list opened on this line is not closed with ']' or misses a comma "
                f"(noticed on line {at})"), opened
    if "quoted scalar" in context:
        return "the quote opened on this line is never closed", opened
    if "undefined alias" in problem:
        return (f"'*' starts a reference to an anchor that is not defined{shown(at)}: quote the value if '*' "
                f"is meant literally"), at
    return (problem or context or "syntax error"), at or opened


_parsed: dict[tuple[str, str], Any] | None = None   # (file, sha256 of its bytes) -> parsed document


@contextlib.contextmanager
def parse_cache(store: dict | None = None) -> Iterator[None]:
    """Within this context, a file whose bytes are unchanged is parsed once (a study's worker loads the same
    diagram for every run; the parse is most of a load). Keyed by content, so an edited file is re-read.
    The loaded documents are only read by the diagram loader, never changed, so sharing them is safe.
    ``store`` keeps the parsed documents across contexts (a worker process keeps one for all its tasks)."""
    global _parsed
    outer = _parsed
    _parsed = store if store is not None else ({} if outer is None else outer)
    try:
        yield
    finally:
        _parsed = outer


def load_yaml_file(path: Path) -> Any:
    """Read and parse a YAML file (see load_yaml_text)."""
    text = read_input_file(path)
    if _parsed is None:
        return load_yaml_text(text, str(path))
    key = (str(path), hashlib.sha256(text.encode("utf-8")).hexdigest())
    if key not in _parsed:
        _parsed[key] = load_yaml_text(text, str(path))
    return _parsed[key]


def entry_lines(seq: Any) -> list[dict]:
    """For a list of mappings, each entry's lines: {"": the entry's line, key: that key's line}."""
    if not isinstance(seq, YList):
        return []
    return [{"": seq.item_line(i), **({str(k): m.key_line(k) for k in m} if isinstance(m, YMap) else {})}
            for i, m in enumerate(seq)]


def line_of(value: Any) -> int | None:
    return getattr(value, "line", None)


# ------------------------------------------------------------------- diagrams given in memory (text or a dict)
#: the YAML of the last diagrams given as text or a dict, by the name their errors cite (``<diagram 'name'>``)
_IN_MEMORY: dict[str, str] = {}
_IN_MEMORY_MAX = 32


def memory_label(name: Any = None) -> str:
    """How errors cite a diagram given as text or a dict: ``<diagram 'name'>`` (``<diagram>`` before its name
    is known or when it has none); there is no file, the line is one of the YAML it was written as."""
    if isinstance(name, str) and name.strip() and "\n" not in name:
        return f"<diagram {name.strip()[:80]!r}>"
    return "<diagram>"


_BASES: dict[str, Path] = {}


def remember_text(label: str, text: str, base: Path | None = None) -> None:
    """Keep ``text`` as the YAML behind ``label``, so that an error citing a line of it can show that line, and
    ``base``, the folder its relative files are found in (:func:`base_of`)."""
    _IN_MEMORY.pop(label, None)
    _IN_MEMORY[label] = text
    if base is not None:
        _BASES[label] = Path(base)
    while len(_IN_MEMORY) > _IN_MEMORY_MAX:
        _BASES.pop(old := next(iter(_IN_MEMORY)), None)
        _IN_MEMORY.pop(old)


def base_of(file: str) -> Path:
    """The folder a diagram's relative files are found in: its file's folder, or for a diagram given in memory
    the base it was given with."""
    return _BASES.get(str(file)) or Path(file).parent


def show_line(exc: Any) -> Any:
    """An error citing a line of a diagram given in memory gets that line of its YAML appended to the message
    (once): the user never saw that YAML, so a line number alone would say nothing. Returns ``exc``."""
    text = _IN_MEMORY.get(str(getattr(exc, "file", None)))
    line = getattr(exc, "line", None)
    if text is None or not isinstance(line, int) or line < 1 or getattr(exc, "_line_shown", False):
        return exc
    lines = text.splitlines()
    if line <= len(lines):
        exc.message = f"{exc.message}\n    {line} | {lines[line - 1].rstrip()[:200]}"
        exc.args = (exc.message,)
        exc._line_shown = True
    return exc
