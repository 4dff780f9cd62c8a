"""The kernel translator: Python kernels (the subset of docs/kernels.md) to C, for the compiled engine
(runner/compiled/cgen.py) and the FMU export (fmu/codegen.py). translate.py translates functions, cexpr.py their
expressions, cvalues.py holds the types and values; the kernel convention itself is blocks/core/kernel.py."""
