"""The plan: the feedthrough graph and its order (graph), the rate schedule (schedule), the solvers' tables
(solvers), the compiler that turns a flat diagram into a checked, ordered Plan (compiler), and what a run should
say before it starts (notices).

May import: runner.model (and quadflow.blocks)."""
