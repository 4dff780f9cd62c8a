"""quadflow in Jupyter: a notebook, executed by nbclient in a real IPython kernel, plots with ``Results.plot()``
and then with plain matplotlib: both figures are in the cells' outputs and the notebook's backend is what it
was; ``Results.view()`` and ``quadflow.view(...)`` show the workbench page inline (an IFrame holding it)."""
from __future__ import annotations

import base64
import html as htmllib
import os
import re
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat", reason="nbformat is not installed (the test extra has it)")
nbclient = pytest.importorskip("nbclient", reason="nbclient is not installed (the test extra has it)")
pytest.importorskip("ipykernel", reason="ipykernel is not installed (the test extra has it)")

LOOP = """
diagram: loop
parameters: {k: 2.0}
solver: {method: rk4, step: 0.01, stop: 2}
blocks:
  ref: {type: Step, time: 0.2, final: 1}
  err: {type: Sum, signs: "+-"}
  g: {type: Gain, gain: k}
  plant: {type: TransferFunction, num: [1], den: [0.5, 1]}
connections:
  - ref.out -> err.in1
  - plant.out -> err.in2
  - err.out -> g.in
  - g.out -> plant.in
log: [plant.out, g.out]
"""

CELLS = [
    "import matplotlib\nbefore = matplotlib.get_backend()\nprint('backend before:', before)",
    "import quadflow\nres = quadflow.simulate('loop.yaml')\nax = res.plot(['plant.out'])",
    "import matplotlib.pyplot as plt\nfig = plt.figure()\nplt.plot([0, 1, 2], [2, 0, 1], 'r-')\n"
    "plt.title('plain matplotlib')",
    "print('backend after:', matplotlib.get_backend(), matplotlib.get_backend() == before)",
    "res.view()",
    "quadflow.simulate('loop.yaml', out='run_a', plots=False)\nquadflow.view('run_a')",
]


@pytest.fixture(scope="module")
def executed(tmp_path_factory):
    where = tmp_path_factory.mktemp("notebook")
    (where / "loop.yaml").write_text(LOOP)
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(c) for c in CELLS]
    env_backend = os.environ.pop("MPLBACKEND", None)         # the kernel chooses its own, as Jupyter does
    try:
        client = nbclient.NotebookClient(nb, timeout=300, kernel_name="python3",
                                         resources={"metadata": {"path": str(where)}})
        client.execute()
    finally:
        if env_backend is not None:
            os.environ["MPLBACKEND"] = env_backend
    return nb, where


def _outputs(cell, kind: str) -> list:
    return [o for o in cell.outputs if kind in o.get("data", {})]


def _text(cell) -> str:
    return "".join(o.get("text", "") for o in cell.outputs if o.get("output_type") == "stream")


def test_results_plot_then_plain_matplotlib_both_show_and_the_backend_stays(executed):
    nb, _ = executed
    before = re.search(r"backend before: (\S+)", _text(nb.cells[0])).group(1)
    assert "inline" in before                                 # the notebook's own backend
    ours, plain = _outputs(nb.cells[1], "image/png"), _outputs(nb.cells[2], "image/png")
    assert len(ours) == 1 and len(plain) == 1                 # each cell shows its figure
    a, b = (base64.b64decode(o["data"]["image/png"]) for o in (ours[0], plain[0]))
    assert a[:8] == b"\x89PNG\r\n\x1a\n" and b[:8] == b"\x89PNG\r\n\x1a\n" and a != b
    after = _text(nb.cells[3])
    assert f"backend after: {before} True" in after


def _page(cell) -> str:
    shown = _outputs(cell, "text/html")
    assert len(shown) == 1
    frame = shown[0]["data"]["text/html"]
    m = re.fullmatch(r'<iframe srcdoc="([^"]*)" [^>]*></iframe>', frame.strip(), re.S)
    assert m, frame[:200]
    return htmllib.unescape(m.group(1))


def test_results_view_and_quadflow_view_show_the_page_inline(executed):
    nb, where = executed
    inline = _page(nb.cells[4])
    assert inline.startswith("<!DOCTYPE html>") and "<script src=" not in inline
    listed = re.findall(r'<li class="qf-sig[^"]*" data-signal="([^"]+)"', inline)
    assert sorted(listed) == ["g.out", "plant.out"]
    assert 'class="qf-level"' in inline                      # the diagram is drawn
    shown = _page(nb.cells[5])
    assert shown == (Path(where) / "run_a.html").read_text()   # the page written beside the folder
    assert sorted(re.findall(r'<li class="qf-sig[^"]*" data-signal="([^"]+)"', shown)) == ["g.out", "plant.out"]
