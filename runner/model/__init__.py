"""Loading and the diagram model: YAML with its lines (yamlio), expressions (expr), units, the block library
and users' imports (library), the Python builder (builder), the loader that flattens a diagram and its subsystems
(diagram) into the flat model (flat), and the nearest-name suggestions every error uses (suggest).

May import: quadflow.blocks only; nothing else of runner/."""
