"""The interpreted tier: the plan turned into specialised Python (pygen, pygen_large for large plans, pycalls the
text of block calls, pysource what both forms share), the non-finite checks (finite), and the Simulation that runs
it (engine).

May import: runner.model, runner.plan, runner.results."""
