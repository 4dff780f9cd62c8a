"""Find a C compiler, build generated C into a shared library, cache it, load it (ctypes).

The compiler is, in this order: ``$QUADFLOW_CC`` (a command line, e.g. ``"clang"`` or ``"zig cc"``), then ``cc``,
``gcc`` or ``clang`` on the PATH, then the ``ziglang`` wheel (``python -m ziglang cc``). The fallback is ziglang
because it is the one complete C toolchain that pip installs on its own (clang with the C library headers for
every platform, no system packages, no network at run time): ``pip install quadflow[compiled]`` makes the
compiled tier work on a machine without a compiler. Without any, ``--engine auto`` stays interpreted.

Flags keep C's arithmetic equal to Python's: ``-ffp-contract=off`` (no fused multiply-add), no -ffast-math;
``-fno-math-errno`` only lets sqrt be the instruction (the same correctly rounded result).

Libraries are cached in ``$QUADFLOW_CACHE`` (default ``~/.cache/quadflow/compiled``) under the SHA-256 of the
source, the compiler's identity and the flags; a cached library is reused by every later run, sweep worker
and process. Writes are atomic (a temporary name, then a rename), so parallel runs may build at once. The cache
is trusted by content, not by name: it lives in a folder of the user's own that nobody else can write (a
shared ``QUADFLOW_CACHE`` gets a private ``uid-N`` folder inside it), and a library is loaded only when its
SHA-256 is the one recorded beside it when it was built; a truncated, changed or foreign entry is rebuilt.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import stat
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from quadflow.blocks.core.errors import QuadflowError

FLAGS = ("-O2", "-std=c99", "-fPIC", "-shared", "-ffp-contract=off", "-fno-math-errno")


class CompilerError(QuadflowError):
    """No C compiler, or the generated C did not compile."""


@dataclass(frozen=True)
class Compiler:
    argv: tuple          # the command, e.g. ("gcc",) or (python, "-m", "ziglang", "cc")
    identity: str        # path and version: part of the cache key

    @property
    def name(self) -> str:
        return " ".join(Path(self.argv[0]).name if i == 0 else a for i, a in enumerate(self.argv))

    def describe(self) -> dict:
        return {"command": " ".join(self.argv), "version": self.identity.split("\n")[-1], "flags": list(FLAGS)}


def _probe(argv: tuple) -> Compiler | None:
    try:
        r = subprocess.run(list(argv) + ["--version"], capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.SubprocessError):
        return None
    if r.returncode != 0:
        return None
    first = (r.stdout or r.stderr).strip().splitlines()
    exe = shutil.which(argv[0]) or argv[0]
    return Compiler(tuple(argv), f"{exe}\n{first[0] if first else '?'}")


_FP_FLAGS = ("-ffast-math", "-Ofast", "-funsafe-math-optimizations", "-fassociative-math", "-freciprocal-math",
             "-ffinite-math-only", "-fno-signed-zeros", "-fcx-limited-range", "-ffp-contract=", "-ffp-model=",
             "-mfpmath=")


def _changes_arithmetic(word: str) -> bool:
    """Whether a flag in QUADFLOW_CC could make the C's arithmetic differ from Python's: the value-changing
    optimisations, and any target instruction set (-march, -mcpu, -mfma, -mavx2, ...: GCC 12 emits fused
    multiply-adds from vectorised code under -march=x86-64-v3 even with -ffp-contract=off). -m64 and -mtune
    (scheduling only) pass."""
    if word == "-ffp-contract=off":
        return False
    if word.startswith(_FP_FLAGS):
        return True
    # a bare -m is not a target flag (QUADFLOW_CC="python -m ziglang cc")
    return word.startswith("-m") and len(word) > 2 and word != "-m64" and not word.startswith("-mtune")


@lru_cache(maxsize=1)
def find_compiler() -> Compiler | None:
    """The C compiler the compiled tier uses, or None (see the module docstring for the order)."""
    env = os.environ.get("QUADFLOW_CC", "").strip()
    if env:
        bad = [w for w in env.split()[1:] if _changes_arithmetic(w)]
        if bad:
            raise CompilerError(f"QUADFLOW_CC={env!r}: {', '.join(bad)} may change floating-point results (an "
                                f"instruction set with fused multiply-add, reassociation, x87 precision), and the "
                                f"compiled tier must equal the interpreted tier bit for bit; give the compiler "
                                f"command without {'it' if len(bad) == 1 else 'them'}")
        c = _probe(tuple(env.split()))
        if c is None:
            raise CompilerError(f"QUADFLOW_CC={env!r} does not run (expected a C compiler command)")
        return c
    for name in ("cc", "gcc", "clang"):
        if shutil.which(name):
            c = _probe((name,))
            if c is not None:
                return c
    try:
        import ziglang  # noqa: F401
    except ImportError:
        return None
    return _probe((sys.executable, "-m", "ziglang", "cc"))


def cache_dir() -> Path:
    """The cache folder as configured (``$QUADFLOW_CACHE``, else the user's cache folder); see private_cache."""
    env = os.environ.get("QUADFLOW_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "quadflow" / "compiled"


def _owned_private(path: Path) -> bool:
    """``path`` is a real folder (no symlink) of this user that nobody else can write."""
    try:
        st = os.lstat(path)
    except OSError:
        return False
    return stat.S_ISDIR(st.st_mode) and st.st_uid == os.getuid() and not st.st_mode & 0o022


def private_cache() -> Path:
    """The folder libraries are cached and loaded from: the configured folder when it is this user's own and
    nobody else can write it (made 0700), else a ``uid-N`` folder of this user's inside it (a shared
    ``QUADFLOW_CACHE``: another user's files there are never loaded). CompilerError when neither can be had."""
    base = cache_dir()
    try:
        base.mkdir(parents=True, exist_ok=True, mode=0o700)
    except OSError as exc:
        raise CompilerError(f"the compiled-library cache {base} cannot be made ({exc.strerror or exc}); set "
                            f"QUADFLOW_CACHE to a folder of yours") from None
    folder = base
    if not _owned_private(base):
        folder = base / f"uid-{os.getuid()}"
        try:
            folder.mkdir(mode=0o700, exist_ok=True)
        except OSError as exc:
            raise CompilerError(f"the compiled-library cache {base} is shared and {folder} cannot be made "
                                f"({exc.strerror or exc}); set QUADFLOW_CACHE to a folder of yours") from None
        if not _owned_private(folder):
            raise CompilerError(f"the compiled-library cache {folder} is not this user's own folder (another "
                                f"user could plant libraries there); set QUADFLOW_CACHE to a folder of yours")
    if stat.S_IMODE(os.lstat(folder).st_mode) != 0o700:
        os.chmod(folder, 0o700)
    return folder


def library_path(source: str, compiler: Compiler) -> Path:
    key = hashlib.sha256("\0".join([source, compiler.identity, " ".join(FLAGS)]).encode()).hexdigest()[:32]
    return private_cache() / f"qf_{key}{'.dll' if os.name == 'nt' else '.so'}"


def _digest_path(lib: Path) -> Path:
    return lib.with_name(lib.name + ".sha256")


def _file_digest(path: Path) -> str:
    with open(path, "rb") as fh:
        return hashlib.file_digest(fh, "sha256").hexdigest()


def cached_entry_problem(lib: Path) -> str:
    """'' when the cached library ``lib`` may be loaded: a regular file of this user's, written by nobody else,
    whose SHA-256 is the one recorded when it was built; else what is wrong with it."""
    try:
        st = os.lstat(lib)
    except FileNotFoundError:
        return "absent"
    if not stat.S_ISREG(st.st_mode):
        return "not a regular file"
    if st.st_uid != os.getuid() or st.st_mode & 0o022:
        return "not this user's own file"
    try:
        recorded = _digest_path(lib).read_text().strip()
        actual = _file_digest(lib)
    except (OSError, UnicodeDecodeError):
        return "its recorded SHA-256 is missing"
    return "" if actual == recorded else "its content is not what was built (truncated or changed)"


def build(source: str, compiler: Compiler | None = None) -> tuple[Path, bool]:
    """(the shared library for ``source``, whether it came from the cache); CompilerError on failure. A cached
    library is used only after cached_entry_problem() finds nothing wrong; a bad entry is rebuilt, with a
    notice on stderr."""
    compiler = compiler or find_compiler()
    if compiler is None:
        raise CompilerError("no C compiler found: install gcc or clang, or `pip install ziglang`, or set "
                            "QUADFLOW_CC")
    lib = library_path(source, compiler)
    problem = cached_entry_problem(lib)
    if not problem:
        return lib, True
    if problem != "absent":
        print(f"note: the cached library {lib} was not used ({problem}): rebuilding it", file=sys.stderr)
        for p in (lib, _digest_path(lib)):
            try:
                p.unlink()
            except FileNotFoundError:
                pass
            except OSError as exc:
                raise CompilerError(f"the cached library {p} is bad ({problem}) and cannot be removed "
                                    f"({exc.strerror or exc})") from None
    with tempfile.TemporaryDirectory(prefix="quadflow-cc-") as tmp:
        c_file = Path(tmp) / "plan.c"
        c_file.write_text(source)
        out = lib.parent / f".{lib.name}.{os.getpid()}.tmp"
        cmd = list(compiler.argv) + list(FLAGS) + [str(c_file), "-o", str(out), "-lm"]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            keep = lib.with_suffix(".failed.c")
            keep.write_text(source)
            out.unlink(missing_ok=True)
            raise CompilerError(f"the generated C did not compile with {compiler.name} (source kept in {keep}): "
                                f"{_own_diagnostics(r.stderr or r.stdout, c_file)}")
        os.chmod(out, 0o700)
        digest = _digest_path(lib).with_name(f".{lib.name}.{os.getpid()}.sha256.tmp")
        digest.write_text(_file_digest(out) + "\n")
        os.replace(digest, _digest_path(lib))     # the digest first: a library is never there without it
        os.replace(out, lib)
    return lib, False


def _own_diagnostics(text: str, c_file: Path) -> str:
    """The compiler's messages about the generated file only: a message about another file (an included
    header, say) could quote that file's lines, and the generated C names no other file but the C headers."""
    prefix = str(c_file) + ":"
    lines = [line.replace(str(c_file), "plan.c") for line in text.splitlines() if line.startswith(prefix)]
    return "\n".join(lines)[:2000] or "(no message about the generated file)"


_LOADED: dict = {}


def load(path: Path) -> ctypes.CDLL:
    lib = _LOADED.get(str(path))
    if lib is None:
        lib = _LOADED[str(path)] = ctypes.CDLL(str(path))
    return lib
