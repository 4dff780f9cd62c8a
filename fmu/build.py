"""Compile C sources into an FMU archive (used by the tests' FMUs and by FMU export).

    build_fmu(sources, model_description_xml, model_identifier, out, fmi_version) -> out

The archive holds ``modelDescription.xml``, ``binaries/<platform>/<model_identifier><ext>`` (the platform folder
FMI prescribes for the version: ``linux64`` / ``win64`` / ``darwin64`` for 2.0, ``x86_64-linux`` ... for 3.0) and,
with ``include_sources``, every source under ``sources/``. ``.c`` files are compiled; headers (``.h``) are only
copied and their folders put on the include path, together with the FMI headers fmpy ships. The compiler also
gets ``-DMODEL_IDENTIFIER=<id>`` and ``-DFMI_VERSION=2`` or ``3`` (and any ``defines`` given).

Errors are :class:`blocks.errors.FMUError`: no C compiler (see :func:`find_compiler`), or a failed compilation
(with the compiler's messages).
"""
from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path
from typing import Mapping, Sequence

from quadflow.blocks.core.errors import FMUError
from quadflow.runner.compiled.ctext import is_c_identifier

FMI_VERSIONS = ("2.0", "3.0")
_MACRO_VALUE = re.compile(r"^[A-Za-z0-9_.\-]*$")


def fmi_headers_dir() -> Path:
    """The folder of the FMI 2 and 3 C headers that fmpy ships."""
    import fmpy
    return Path(fmpy.__file__).parent / "c-code"


def platform_folder(fmi_version: str) -> str:
    """The binaries/ sub-folder of this platform for an FMI version ('linux64' for 2.0, 'x86_64-linux' for 3.0)."""
    import fmpy
    return fmpy.platform if fmi_version.startswith("2") else fmpy.platform_tuple


def library_name(model_identifier: str) -> str:
    import fmpy
    return model_identifier + fmpy.sharedLibraryExtension


def find_compiler() -> list[str]:
    """The C compiler command: $CC if set, else the compiled engine's (runner/compiled/ccompile.py: $QUADFLOW_CC, cc,
    gcc or clang on PATH, then the ziglang wheel); FMUError if there is none."""
    if os.environ.get("CC", "").strip():
        return os.environ["CC"].split()
    from quadflow.runner.compiled.ccompile import find_compiler as engine_compiler
    compiler = engine_compiler()
    if compiler is None:
        raise FMUError("no C compiler found: building an FMU needs gcc, clang or cc on PATH, the ziglang wheel "
                       "(pip install ziglang), or CC set")
    return list(compiler.argv)


def build_fmu(sources: Sequence[Path], model_description_xml: str, model_identifier: str, out: Path,
              fmi_version: str = "2.0", include_sources: bool = True, *,
              defines: Mapping[str, str] | None = None, cflags: Sequence[str] = ()) -> Path:
    """Compile ``sources`` into a shared library and zip it with the model description into ``out``.

    ``sources``: .c files to compile and .h files to ship (their folders go on the include path).
    ``model_description_xml``: the text of modelDescription.xml (written as given).
    ``model_identifier``: the library's file name stem; must match the XML's modelIdentifier.
    ``fmi_version``: "2.0" or "3.0" (selects the binaries folder and ``-DFMI_VERSION``).
    Returns ``out``. Raises FMUError on a missing compiler, a missing source or a compilation error."""
    if fmi_version not in FMI_VERSIONS:
        raise FMUError(f"build_fmu: fmi_version must be one of {', '.join(FMI_VERSIONS)}, got {fmi_version!r}")
    if not is_c_identifier(model_identifier):
        raise FMUError(f"build_fmu: model identifier {model_identifier!r} is not a C identifier")
    srcs = [Path(s) for s in sources]
    missing = [str(s) for s in srcs if not s.is_file()]
    if missing:
        raise FMUError(f"build_fmu: source file not found: {', '.join(missing)}")
    c_files = [s for s in srcs if s.suffix.lower() == ".c"]
    if not c_files:
        raise FMUError("build_fmu: no .c file among the sources")
    cc = find_compiler()
    out = Path(out)
    include_dirs = [fmi_headers_dir()] + sorted({s.resolve().parent for s in srcs})
    macros = {"MODEL_IDENTIFIER": model_identifier, "FMI_VERSION": fmi_version[0]}
    macros.update(defines or {})
    bad = [f"{k}={v}" for k, v in macros.items() if not is_c_identifier(k) or not _MACRO_VALUE.match(str(v))]
    if bad:
        raise FMUError(f"build_fmu: a define must be an identifier set to a plain value (letters, digits, _ . -), "
                       f"got {', '.join(map(repr, bad))}")
    with tempfile.TemporaryDirectory(prefix="quadflow-build-") as tmp:
        lib = Path(tmp) / library_name(model_identifier)
        cmd = [*cc, "-dynamiclib" if sys.platform == "darwin" else "-shared", "-fPIC", "-O2", "-Wall",
               "-fvisibility=default"]
        cmd += [f"-I{d}" for d in include_dirs]
        cmd += [f"-D{k}={v}" for k, v in macros.items()]
        cmd += list(cflags) + [str(c) for c in c_files] + ["-o", str(lib), "-lm"]
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        except OSError as exc:
            raise FMUError(f"could not run the C compiler {' '.join(cc)}: {exc}") from None
        except subprocess.TimeoutExpired:
            raise FMUError(f"compiling {model_identifier} timed out (5 min)") from None
        if proc.returncode != 0:
            msg = (proc.stderr or proc.stdout).strip()
            if len(msg) > 4000:
                msg = msg[:4000] + f"\n... ({len(msg) - 4000} more characters)"
            raise FMUError(f"compiling FMU '{model_identifier}' failed ({Path(cc[0]).name} exit code "
                           f"{proc.returncode}):\n{msg}")
        out.parent.mkdir(parents=True, exist_ok=True)
        partial = out.with_name(out.name + ".part")
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.writestr("modelDescription.xml", model_description_xml)
            zf.write(lib, f"binaries/{platform_folder(fmi_version)}/{lib.name}")
            if include_sources:
                for s in srcs:
                    zf.write(s, f"sources/{s.name}")
        os.replace(partial, out)
    return out
