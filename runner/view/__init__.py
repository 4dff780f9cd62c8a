"""The workbench page: one self-contained HTML file (Bokeh's standalone output, every script and style inline)
that shows a diagram (navigable, subsystem by subsystem), a run's logged signals, several runs compared, or a
study's table and its metrics against its parameters. It owns reading what a page shows (``sources``), the
display's thinning of long signals (``downsample``), the diagram's navigable SVG (``diagram``) and the page
itself (``page``).

May import: runner.model, runner.plan, runner.results, runner.drawing, runner.run, runner.studies."""
