"""The compiled tier: the plan as C (cgen, cloops its loops, ctext the one gate for user text), the C compiler
search and cache (ccompile), the kernel translator (ctranslate), and the CompiledSimulation that runs the built
library (ctier).

May import: runner.model, runner.plan, runner.results."""
