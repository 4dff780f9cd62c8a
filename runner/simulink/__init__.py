"""Simulink models in: reading .slx and .mdl files without MATLAB and writing them as quadflow diagrams.

Owns the safe reading of a model file (`source`: size limits, the zip's member names and sizes, XML without
entities or external references), the two file formats (`slx`: the OPC zip with ``simulink/blockdiagram.xml``
and, in newer releases, ``simulink/systems/system_N.xml``; `mdl`: the older text format) read into one model
tree (`tree`), MATLAB expressions turned into quadflow expressions (`mexpr`), ``.mat`` files (`matfile`: MAT v5
with scipy.io, v7.3 with h5py), the table of Simulink blocks and their quadflow twins (`blocks`), the
translation of a model into diagrams with its signal routing resolved (`translate`), the YAML written (`write`),
the import report (`report`) and the import itself (`importer`).

May import: runner.model, runner.plan, runner.results, runner.run.
"""
