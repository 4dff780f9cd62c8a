"""Drawings of diagrams: the layout of blocks and wires (layout), its SVG (render), and the draw command's plan
(draw).

May import: runner.model, runner.plan."""
