"""The block library as the loader sees it: built-in families, installed plug-ins, and users' Python files."""
from __future__ import annotations

import hashlib
import importlib.util
import inspect
import linecache
import re
from importlib.metadata import entry_points
from pathlib import Path

from quadflow import blocks
from quadflow.blocks.core.base import REGISTRY, Block, check_param_names
from quadflow.blocks.core.errors import DiagramError

from .suggest import nearest

ENTRY_POINT_GROUP = "quadflow.blocks"
USER_MODULE = "quadflow_user_"        # prefix of the module names given to users' imported files
_loaded = False
_user_modules: dict[Path, tuple[str, object]] = {}     # path -> (SHA-256 of the text imported, module)
_imported = 0


def library() -> dict[str, type[Block]]:
    """Every registered block type: the built-in families and the ``quadflow.blocks`` entry points."""
    global _loaded
    if not _loaded:
        blocks.load_library()
        for ep in entry_points(group=ENTRY_POINT_GROUP):
            try:
                obj = ep.load()
            except Exception as exc:
                raise DiagramError(f"block plug-in '{ep.name}' ({ep.value}) failed to load: {exc}") from None
            if inspect.isclass(obj) and issubclass(obj, Block):
                _register(obj, ep.value)
            elif inspect.ismodule(obj):
                _register_module_blocks(obj)
        _loaded = True
    return REGISTRY


def block_class(type_name: str) -> type[Block]:
    """The class registered under ``type_name``; an unknown name lists the nearest valid ones."""
    reg = library()
    cls = reg.get(type_name)
    if cls is None:
        near = nearest(type_name, reg, n=3, cutoff=0.5)
        case = " (names are case-sensitive)" if near and near[0].lower() == type_name.lower() else ""
        hint = f"; nearest: {', '.join(near)}{case}" if near else ""
        raise DiagramError(f"unknown block type '{type_name}'{hint} (`quadflow blocks` lists them all)")
    return cls


def _register(cls: type[Block], origin: str) -> None:
    name = cls.__dict__.get("type_name") or cls.__name__
    try:
        check_param_names(cls)
    except TypeError as exc:
        raise DiagramError(f"{origin}: {exc}") from None
    existing = REGISTRY.get(name)
    user_defined = existing is not None and existing.__module__.startswith(USER_MODULE)
    if existing is not None and existing is not cls and existing.__module__ != cls.__module__ and not user_defined:
        # a user's file may replace another user's type of the same name, never a library block
        raise DiagramError(f"block type '{name}' from {origin} clashes with the built-in {existing.__module__}.{name}")
    cls.type_name = name
    REGISTRY[name] = cls


def _register_module_blocks(module) -> None:
    for obj in vars(module).values():
        if inspect.isclass(obj) and issubclass(obj, Block) and obj is not Block and obj.__module__ == module.__name__:
            _register(obj, getattr(module, "__file__", module.__name__))


def register_user_module(path: Path):
    """Import a user's Python file (``imports:`` in a diagram), register the Block classes it defines, and
    return the module. A file is imported once per process for as long as its text stays the same; an edited
    file is imported again (as a new module: the kernels and blocks of both tiers come from the new text)."""
    global _imported
    path = Path(path).resolve()
    library()
    if not path.is_file():
        raise DiagramError(f"imports: {path} is not a regular file (a Python file is expected)")
    try:
        source = path.read_bytes()
        digest = hashlib.sha256(source).hexdigest()
    except OSError as exc:
        raise DiagramError(f"imports: {path} cannot be read ({exc.strerror or exc})") from None
    known = _user_modules.get(path)
    if known is not None and known[0] == digest:
        return known[1]
    _imported += 1
    name = f"{USER_MODULE}{_imported}_{re.sub(r'[^A-Za-z0-9_]', '_', path.stem)}"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    before = dict(REGISTRY)
    try:
        # compiled from the text just hashed, never from a __pycache__ file: a .pyc is trusted on the source's
        # size and whole-second mtime, so a file rewritten within the same second at the same size would run
        # its old code; and the lines the translator reads are this text's
        linecache.checkcache(str(path))
        exec(compile(source, str(path), "exec", dont_inherit=True), module.__dict__)  # noqa: S102 - imports: is Python
    except BaseException:
        _restore(before)                  # nothing of a failed import stays registered
        raise
    for type_name, cls in list(REGISTRY.items()):     # what @register did while the file ran
        old = before.get(type_name)
        if old is not None and old is not cls and not old.__module__.startswith(USER_MODULE):
            _restore(before)
            raise DiagramError(f"{path}: block type '{type_name}' clashes with the built-in "
                               f"{old.__module__}.{type_name}")
    _user_modules[path] = (digest, module)
    _register_module_blocks(module)
    return module


def _restore(before: dict) -> None:
    REGISTRY.clear()
    REGISTRY.update(before)


def import_user_file(item: object, base: Path, file: str, line: int | None, allow_outside: bool = False,
                     tree: Path | None = None):
    """The ``imports:`` policy, in one place (the loader and ``blocks``/``schema --diagram`` use it): ``item``
    must be a .py file inside the folder tree of the diagram ``file`` that names it (``base``, symlinks
    resolved) and inside ``tree`` (the top diagram's folder, for a subsystem) unless ``allow_outside``;
    importing it runs its code, and whatever that raises (SystemExit and KeyboardInterrupt included) becomes a
    DiagramError naming the file and line. Returns the module."""
    if not isinstance(item, str) or not item.endswith(".py") or "\0" in item:
        raise DiagramError(f"imports: expected a .py file name, got {item!r}", file=file, line=line)
    try:
        target = (base / item).resolve()
        own = base.resolve()
        top = own if tree is None else Path(tree).resolve()
    except (RuntimeError, OSError) as exc:
        raise DiagramError(f"imports: {item} cannot be resolved ({exc}): a symlink loop?", file=file,
                           line=line) from None
    if not allow_outside and not target.is_relative_to(own):
        raise DiagramError(f"imports: {item} lies outside the diagram's folder {own} (an import runs Python "
                           f"code; allow files elsewhere with --allow-imports-outside)", file=file, line=line)
    if not allow_outside and not target.is_relative_to(top):
        raise DiagramError(f"imports: {item} lies outside the top diagram's folder {top}: this subsystem was "
                           f"taken from outside it, and its imports would run Python code from there (allow "
                           f"it with --allow-imports-outside)", file=file, line=line)
    if not target.is_file():
        raise DiagramError(f"imports: file not found: {target}", file=file, line=line)
    try:
        return register_user_module(target)
    except DiagramError as exc:
        raise exc.located(file=file, line=line)
    except BaseException as exc:  # noqa: BLE001 - the user's code stopped its own import: report it
        what = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
        raise DiagramError(f"imports: {item} failed to import: {what}", file=file, line=line) from None
