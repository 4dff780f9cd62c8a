"""Drawings people can read: the flagship at depths 1 and 2, checked on the geometry that was drawn (text
extents from matplotlib's renderer, wire points, block rectangles), and written as SVG, PDF and PNG."""
from __future__ import annotations

from pathlib import Path

import pytest

from quadflow.runner.api import compile
from quadflow.runner.cli import main
from quadflow.runner.drawing.draw import draw, first_sentence, level_graph
from quadflow.runner.drawing.layout import _isotonic

ROOT = Path(__file__).resolve().parents[2]
FLAGSHIP = ROOT / "diagrams" / "hybrid_flight.yaml"


def overlaps(a, b, tol=0.5):
    return a[0] < b[2] - tol and b[0] < a[2] - tol and a[1] < b[3] - tol and b[1] < a[3] - tol


def label_overlaps(drawn):
    t = drawn.texts
    return [(t[i][0], t[j][0]) for i in range(len(t)) for j in range(i + 1, len(t)) if overlaps(t[i][1], t[j][1])]


def segments(drawn):
    for w in drawn.wires:
        yield from zip(w, w[1:])


def crosses(seg, box, tol=1.0):
    """A horizontal or vertical segment passing through the inside of a box (touching its edge is fine)."""
    (x0, y0), (x1, y1) = seg
    bx0, by0, bx1, by1 = box
    if abs(y0 - y1) < 1e-6:
        return by0 + tol < y0 < by1 - tol and min(x0, x1) < bx1 - tol and max(x0, x1) > bx0 + tol
    return bx0 + tol < x0 < bx1 - tol and min(y0, y1) < by1 - tol and max(y0, y1) > by0 + tol


@pytest.fixture(scope="module")
def plan():
    return compile(FLAGSHIP)


@pytest.fixture(scope="module")
def drawings(plan, tmp_path_factory):
    out = tmp_path_factory.mktemp("draw")
    return {d: (draw(plan, out / f"depth{d}.svg", depth=d), out / f"depth{d}.svg") for d in (1, 2)}


@pytest.mark.parametrize("depth", [1, 2])
def test_no_two_labels_overlap(drawings, depth):
    drawn, _ = drawings[depth]
    assert len(drawn.texts) > (80 if depth == 1 else 250)
    assert label_overlaps(drawn) == []


@pytest.mark.parametrize("depth", [1, 2])
def test_every_wire_stays_inside_the_image_and_outside_the_blocks(drawings, depth):
    drawn, _ = drawings[depth]
    assert len(drawn.wires) >= (19 if depth == 1 else 130)
    for w in drawn.wires:
        for x, y in w:
            assert 0 <= x <= drawn.width and 0 <= y <= drawn.height, (x, y)
    for seg in segments(drawn):
        for kind, box in drawn.blocks:
            assert not crosses(seg, box), (seg, kind, box)
    for text, box in drawn.texts:                         # no wire is drawn through a label
        assert not any(crosses(seg, box, tol=0.5) for seg in segments(drawn)), text


def test_the_checks_would_see_a_fault(drawings):
    """Negative control: the same checks flag a label moved onto another and a wire leaving the image."""
    drawn, _ = drawings[1]
    (t0, b0), (t1, _b1) = drawn.texts[1], drawn.texts[2]
    moved = type(drawn)(drawn.width, drawn.height, [(t0, b0), (t1, b0)], [], [])
    assert label_overlaps(moved) == [(t0, t1)]
    x0, y0, x1, y1 = drawn.blocks[0][1]
    assert crosses(((x0 - 10, (y0 + y1) / 2), (x1 + 10, (y0 + y1) / 2)), drawn.blocks[0][1])


def test_depth_1_shows_subsystems_as_boxes_with_their_port_names(plan):
    g = level_graph(plan.diagram.tree, "", 1, plan)
    nodes = {n.id: n for n in g.nodes}
    assert nodes["ctrl"].kind == "subsystem" and nodes["plant"].kind == "subsystem"
    assert nodes["ctrl"].inputs == ["target", "psi_target", "pos", "vel_i", "psi", "gyro", "accel", "drift_enable"]
    assert "specific_force" in nodes["plant"].outputs
    wires = {(g.nodes[[n.id for n in g.nodes].index(e.src)].outputs[e.sport], e.dst) for e in g.edges}
    assert ("throttle", "esc") in wires and ("position", "ctrl") in wires        # through the subsystem ports
    assert len(g.edges) == 19                              # the 17 connection lines with their fan-out: 19 wires


def test_depth_2_opens_the_top_level_subsystems(plan, drawings):
    g = level_graph(plan.diagram.tree, "", 2, plan)
    nodes = {n.id: n for n in g.nodes}
    assert nodes["ctrl"].kind == "frame" and nodes["ctrl"].child is not None
    inner = {n.id: n for n in nodes["ctrl"].child.nodes}
    assert inner["position"].kind == "subsystem" and inner["cf"].kind == "block"   # one level opened
    texts = {t for t, _ in drawings[2][0].texts}
    assert {"ctrl: fig02_hybrid_controller", "plant: plant_native", "supervisor", "quad"} <= texts


def test_svg_pdf_and_png_are_written(plan, drawings, tmp_path, capsys):
    assert drawings[1][1].read_text()[:200].lstrip().startswith("<?xml")
    assert main(["draw", str(FLAGSHIP), "--out", str(tmp_path / "f.pdf"), "--page", "A4"]) == 0
    assert (tmp_path / "f.pdf").read_bytes()[:5] == b"%PDF-"
    out = capsys.readouterr().out
    assert "scaled to fit A4" in out
    assert main(["draw", str(FLAGSHIP), "--out", str(tmp_path / "f.png"), "--depth", "2"]) == 0
    assert (tmp_path / "f.png").read_bytes()[:4] == b"\x89PNG"
    assert main(["draw", str(FLAGSHIP), "--out", str(tmp_path / "f.jpg")]) == 2
    assert main(["draw", str(FLAGSHIP), "--depth", "0", "--out", str(tmp_path / "g.png")]) == 2


def test_the_flagship_at_depth_1_fits_an_a4_page_with_readable_text(plan, tmp_path):
    drawn = draw(plan, tmp_path / "a4.pdf", depth=1, page="A4")
    w, h = drawn.inches
    assert w <= 11.69 and h <= 8.27                         # A4 landscape, in inches
    assert 7 * drawn.font_scale >= 5.0                      # port labels at 5 pt or more
    assert label_overlaps(drawn) == []


def test_feedback_of_a_small_loop_stays_inside(write, tmp_path):
    path = write("loop.yaml", """
        diagram: loop
        description: A PI loop. Fig. 1 of nothing.
        solver: {method: rk4, step: 0.01, stop: 1}
        blocks:
          ref: {type: Step, time: 0}
          err: {type: Sum, signs: "+-"}
          pi: {type: PID, kp: 1, ki: 1}
          plant: {type: TransferFunction, num: [1], den: [1, 1]}
          self: {type: Integrator}
          g: {type: Gain, gain: -1}
        connections:
          - ref.out -> err.in1
          - err.out -> pi.ref
          - plant.out -> err.in2, pi.meas
          - pi.out -> plant.in
          - self.out -> g.in
          - g.out -> self.in
        """)
    drawn = draw(compile(path), tmp_path / "loop.png")
    assert label_overlaps(drawn) == []
    assert all(0 <= x <= drawn.width and 0 <= y <= drawn.height for w in drawn.wires for x, y in w)
    for seg in segments(drawn):
        assert not any(crosses(seg, box) for _k, box in drawn.blocks)
    below = max(y for w in drawn.wires for _x, y in w)
    assert below > max(b[3] for _k, b in drawn.blocks)     # the feedback runs on a lane below the blocks


def test_first_sentence_and_isotonic_by_hand():
    assert first_sentence("The paper's flight (Fig. 2 closed) - a mission. More.") == "The paper's flight (Fig. 2 closed)"
    assert first_sentence("Eq. 15 rotated. Then more") == "Eq. 15 rotated"
    assert _isotonic([3.0, 1.0, 2.0]) == [2.0, 2.0, 2.0]
    assert _isotonic([1.0, 3.0, 2.0, 4.0]) == [1.0, 2.5, 2.5, 4.0]
