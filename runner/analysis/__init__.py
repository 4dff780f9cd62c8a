"""Analysis and tuning of diagrams: trim, linearization, frequency response and gain tuning.

operating_point (a plan evaluated at a chosen t, x, u), signals (analysis points), linearize, trim,
frequency (loops: Bode, margins, bandwidth), swept_sine (the independent check by simulation), tune (gain
tuning studies), rules (classic tuning rules), cli (the commands).

May import: runner.model, runner.plan, runner.results, runner.interpreted (the swept-sine check simulates),
runner.run."""
