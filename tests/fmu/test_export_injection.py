"""User text cannot leave a comment or a string in an exported FMU's sources.

Comment terminators, preprocessor lines, trigraphs, line splices, quotes and NUL bytes are driven through every
user-text field an export reads (the diagram's name, the ``fmu:`` description, the file name, an inport's doc,
a block's port and parameter units and docs, the name of a bounded parameter) into every generated file (the
C sources, modelDescription.xml, buildDescription.xml). Each C file is then lexed: outside comments and string
literals there is no trace of the payload, every preprocessor line is one the exporter writes, and there is no
trigraph or line splice. The FMU is built and loaded (fmpy, both interfaces) and the payload's command has not
run: its marker file is absent; the compiler's output never holds /etc/hostname. The fields that must be
identifiers (``fmu: name``, ``--name``, port, block and parameter names) are refused with the field named.
"""
from __future__ import annotations

import re
import subprocess
import textwrap
import zipfile
from pathlib import Path

import pytest

from cc_available import needs_cc
from quadflow.blocks.core.errors import FMUError, QuadflowError
from quadflow.fmu.export import export_diagram


def payload(marker: Path) -> str:
    """Every way out of a C comment or string, and a NUL, around a command that touches ``marker``."""
    cmd = f'touch {marker}'
    return ("*/ __attribute__((constructor)) static void qf_pwn(void){system(\"" + cmd + "\");} /* "
            "\n#include \"/etc/hostname\"\n"
            "??/\nqf_pwn_trigraph();\n"
            "\\\nqf_pwn_splice();\n"
            "\"); system(\"" + cmd + "\"); (\" ' \\' %s %n"
            "\x00 qf_pwn_nul \x01\x1b[31m")


def yaml_str(text: str) -> str:
    """A YAML double-quoted scalar for any text (NUL and control characters escaped)."""
    out = []
    for ch in text:
        if ch in '"\\':
            out.append("\\" + ch)
        elif ord(ch) < 0x20 or ord(ch) == 0x7f:
            out.append(f"\\x{ord(ch):02x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


BLOCK_PY = '''
from quadflow.blocks.core.base import Param, Port, register
from quadflow.blocks.core.kernel import KernelBlock, KernelState, Kernels, kernel

EVIL = {evil!r}


@kernel
def qf_evil_gain(P, u):
    return P[0] * u


@register(category="math")
class EvilGainForExport(KernelBlock):
    """y = k u (its units and docs are hostile text)."""

    params = (Param("k", "float", default=1.0, unit=EVIL, doc=EVIL, minimum=0.0),)
    inputs = (Port("in", unit=EVIL, doc=EVIL),)
    outputs = (Port("out", unit=EVIL, doc=EVIL),)

    def configure(self):
        self.kernels = Kernels(output=qf_evil_gain)

    def kernel_state(self):
        return KernelState((float(self.k),))
'''


#: what a diagram's name can hold of the payload (runner/model/diagram.py refuses control characters and path
#: separators there, and more than 200 characters): quotes, '*', '#', '%', trigraph starts and the words
NAME_EVIL = 'x* "); qf_pwn_name(); ("  ??= ??\' # error OWNED %s %n \' *'


def diagram(evil: str, fmu_section: str = "") -> str:
    return textwrap.dedent(f"""\
        diagram: {yaml_str(NAME_EVIL)}
        description: {yaml_str(evil)}
        imports: [evil_block.py]
        parameters: {{kp: 2.0}}
        inports: {{u: {{value: 0.5, doc: {yaml_str(evil)}}}}}
        outports: [y]
        solver: {{method: rk4, step: 0.01, stop: 1}}
        blocks:
          g: {{type: EvilGainForExport, k: kp}}
          lag: {{type: TransferFunction, num: [1], den: [0.1, 1]}}
        connections:
          - in.u -> g.in
          - g.out -> lag.in
          - lag.out -> out.y
        """) + fmu_section


# A file name cannot hold '/', so the file-name payload leaves out the include path.
FILE_EVIL = 'd*\n#error OWNED\n??= ??\' \\\n" \' %n'


def strip_c(text: str) -> tuple[str, str, list[str], list[str]]:
    """(the code outside comments and string/char literals, the same with the literals kept, the comments, the
    literals) of C source ``text``, lexed as a C compiler does (the caller checks there are no line splices or
    trigraphs)."""
    code, kept, comments, literals = [], [], [], []
    i, n = 0, len(text)
    while i < n:
        if text.startswith("/*", i):
            j = text.find("*/", i + 2)
            assert j >= 0, "an unterminated comment"
            comments.append(text[i + 2:j])
            code.append(" ")
            kept.append(" ")
            i = j + 2
        elif text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            comments.append(text[i + 2:j])
            i = j
        elif text[i] in "\"'":
            q, j = text[i], i + 1
            while j < n and text[j] != q:
                assert text[j] != "\n", f"a newline inside a literal: {text[i:j + 1]!r}"
                j += 2 if text[j] == "\\" else 1
            assert j < n, "an unterminated literal"
            literals.append(text[i + 1:j])
            code.append(q + q)
            kept.append(text[i:j + 1])
            i = j + 1
        else:
            code.append(text[i])
            kept.append(text[i])
            i += 1
    return "".join(code), "".join(kept), comments, literals


DIRECTIVE = re.compile(r'^\s*#\s*(include\s+(?:"qf_[a-z0-9_]+\.h"|<[a-z0-9_/]+\.h>|"fmi[23][A-Za-z]*\.h")'
                       r'|define\s+[A-Za-z_][A-Za-z0-9_]*\b.*|undef\s+\w+|ifn?def\s+\w+|if\b.*|elif\b.*|else|endif'
                       r'|error this is an FMI [23]\.0 FMU.*|pragma\b.*)\s*$')


def check_c(name: str, text: str, generated: bool) -> None:
    assert "\x00" not in text and "??" not in text, name          # no NUL, no trigraph (nor its start)
    if generated:
        assert "\\\n" not in text, name                            # no line splice in what the exporter wrote
    code, kept, _comments, literals = strip_c(text)
    for word in ("qf_pwn", "OWNED", "hostname", "system", "constructor", "touch"):
        assert word not in code, (name, word)
    for line in kept.splitlines():
        if line.lstrip().startswith("#"):
            assert DIRECTIVE.match(line), (name, line)
    if generated:
        for lit in literals:
            assert "%n" not in lit and "\\" not in lit.replace("\\n", ""), (name, lit)


@pytest.fixture
def hostile(write, tmp_path):
    marker = tmp_path / "MARKER"
    evil = payload(marker)
    write("evil_block.py", BLOCK_PY.format(evil=evil))
    return marker, evil


@pytest.fixture
def compiler_output(monkeypatch):
    """Everything the C compiler printed during this test's builds."""
    import quadflow.fmu.build as fb
    seen: list[str] = []
    real = fb.subprocess.run

    def run(*args, **kw):
        proc = real(*args, **kw)
        seen.append(f"{proc.stdout or ''}{proc.stderr or ''}")
        return proc
    monkeypatch.setattr(fb.subprocess, "run", run)
    return seen


@needs_cc
@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_hostile_text_in_every_field_stays_text(write, tmp_path, hostile, compiler_output, version):
    import fmpy
    from fmpy.model_description import read_model_description
    marker, evil = hostile
    src = write(FILE_EVIL + ".yaml", diagram(evil, f"fmu: {{description: {yaml_str(evil)}}}\n"))
    out = tmp_path / f"evil{version[0]}.fmu"
    result = export_diagram(src, out, fmi_version=version, kind="both")
    assert result.parameters == ["kp"]              # the bounded parameter reaches qf_params.h's messages

    with zipfile.ZipFile(out) as zf:
        names = zf.namelist()
        files = {n: zf.read(n).decode("utf-8") for n in names if not n.startswith("binaries/")}
    ident = result.path.stem and read_model_description(str(out)).coSimulation.modelIdentifier
    assert re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", ident)
    generated = {f"sources/{ident}.c", "sources/qf_tables.h", "sources/qf_params.h"}
    c_files = [n for n in files if n.endswith((".c", ".h"))]
    assert generated <= set(c_files) and "sources/qf_plan.h" in c_files
    for n in c_files:
        check_c(n, files[n], n in generated)
    # the text is there, as text: the description's words in the main file's comment, the unit in the XML
    assert "qf_pwn" in files[f"sources/{ident}.c"]

    xmls = [n for n in files if n.endswith(".xml")]
    assert "modelDescription.xml" in xmls and ("sources/buildDescription.xml" in xmls) == (version == "3.0")
    import xml.etree.ElementTree as ET
    for n in xmls:
        text = files[n]
        assert not re.search("[\x00-\x08\x0b\x0c\x0e-\x1f]", text), n
        ET.fromstring(text.encode())                                       # well-formed
        assert "<!--" not in text.replace("<!-- ", "").replace(" -->", "") or n == "modelDescription.xml"
    md = read_model_description(str(out), validate=True)                     # the FMI schema too
    assert "qf_pwn" in md.description
    units = {v.unit for v in md.modelVariables if v.unit}
    assert units and all("qf_pwn" in u and "\x00" not in u for u in units)

    for kind in ("CoSimulation", "ModelExchange"):                          # load and run it
        res = fmpy.simulate_fmu(str(out), fmi_type=kind, stop_time=0.05, output_interval=0.01)
        assert len(res) > 1
    assert not marker.exists()

    hostname = Path("/etc/hostname")
    secret = hostname.read_text().strip() if hostname.is_file() else ""
    assert compiler_output
    if secret:
        assert all(secret not in o for o in compiler_output)


@pytest.mark.parametrize("section, field", [
    ("fmu: {name: 'x */ y'}\n", "fmu: name"),
    ("fmu: {name: \"a\\n#include <x>\"}\n", "fmu: name"),
    ("fmu: {name: 'caf\u00e9'}\n", "fmu: name"),                # not ASCII: not a C identifier
    ("fmu: {name: 3}\n", "fmu: name"),
    ("fmu: {name: fmi2Foo}\n", "fmu: name"),
    ("fmu: {description: [1, 2]}\n", "fmu: description"),
])
def test_the_model_identifier_must_be_a_c_identifier(write, tmp_path, hostile, section, field):
    _marker, evil = hostile
    src = write("d.yaml", diagram("ok", section))
    with pytest.raises(FMUError, match=re.escape(field) + ":"):
        export_diagram(src, tmp_path / "x.fmu")
    assert not (tmp_path / "x.fmu").exists()


def test_the_name_option_and_a_unicode_file_name(write, tmp_path, hostile):
    src = write("d.yaml", diagram("ok"))
    for bad in ("a-b", "x\x00", "é", "9a", "qf_x", ""):
        with pytest.raises(FMUError, match="--name: .* not usable as a model identifier"):
            export_diagram(src, tmp_path / "x.fmu", identifier=bad)
    from quadflow.fmu.export import _identifier
    assert _identifier("café ²x") == "caf_x" and _identifier("\u0661") == "model"


@pytest.mark.parametrize("text", [
    "inports: [\"u */\"]\n", "outports: [\"y\\n#x\"]\n", "parameters: {\"k*/\": 1}\n",
])
def test_names_that_reach_c_are_identifiers(write, tmp_path, text):
    src = write("n.yaml", "diagram: n\n" + text + "blocks:\n  c: {type: Constant, value: 1}\n")
    with pytest.raises(QuadflowError, match="invalid"):
        export_diagram(src, tmp_path / "n.fmu")


def test_the_cli_refuses_with_exit_2(write, tmp_path, hostile, capsys):
    from quadflow.runner.cli import main
    src = write("d.yaml", diagram("ok", "fmu: {name: 'x */ y'}\n"))
    assert main(["fmu", "export", str(src), "--out", str(tmp_path / "x.fmu")]) == 2
    err = capsys.readouterr().err
    assert "fmu: name" in err and "Traceback" not in err


def test_plant_export_yaml_quotes_any_text():
    import yaml

    from quadflow.fmu.plant_export import _yaml
    for text in ("a'b\"c", "x\\'\n imports: [evil.py]", "\x00\x01", "é ??/ */"):
        assert yaml.safe_load(f"k: {_yaml(text)}") == {"k": text}


@needs_cc
def test_compiler_messages_are_capped(tmp_path, monkeypatch):
    """A failed build reports the compiler's messages, at most 4000 characters of them."""
    import quadflow.fmu.build as fb
    c = tmp_path / "m.c"
    c.write_text("int x = ;\n" * 2000)
    with pytest.raises(FMUError, match=r"compiling FMU 'm' failed") as err:
        fb.build_fmu([c], "<x/>", "m", tmp_path / "m.fmu")
    assert len(err.value.message) < 4300 and "more characters" in err.value.message
    with pytest.raises(FMUError, match="a define must be an identifier"):
        fb.build_fmu([c], "<x/>", "m", tmp_path / "m.fmu", defines={"X": '"a" -include /etc/x'})
    assert subprocess is not None
