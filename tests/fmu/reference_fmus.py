"""The Modelica Reference FMUs (Feedthrough, StateSpace), built from their sources when a checkout is at hand.

The sources are not part of this repository: set QUADFLOW_REFERENCE_FMUS to a checkout of
github.com/modelica/Reference-FMUs (its Feedthrough/, StateSpace/, src/ and include/ folders are used), else
the tests that need them skip.

    path = build_reference("Feedthrough", "3.0", out_dir)       # None without a checkout
"""
from __future__ import annotations

import os
from pathlib import Path

from quadflow.fmu.build import build_fmu

#: the models and the FMI versions they exist in (StateSpace has FMI 3 arrays only)
MODELS = {"Feedthrough": ("2.0", "3.0"), "StateSpace": ("3.0",)}


def reference_root() -> Path | None:
    root = os.environ.get("QUADFLOW_REFERENCE_FMUS", "").strip()
    if not root:
        return None
    path = Path(root)
    return path if (path / "src" / "cosimulation.c").is_file() else None


def build_reference(model: str, fmi_version: str, out_dir: Path) -> Path | None:
    """Compile the Reference FMU ``model`` for ``fmi_version`` into out_dir (None without the sources)."""
    root = reference_root()
    if root is None or fmi_version not in MODELS.get(model, ()):
        return None
    v = fmi_version[0]
    xml = (root / model / f"FMI{v}.xml").read_text()
    srcs = [root / model / "model.c", root / "src" / f"fmi{v}Functions.c", root / "src" / "cosimulation.c",
            root / model / "config.h", root / "include" / "model.h", root / "include" / "cosimulation.h"]
    out = Path(out_dir) / f"{model}_fmi{v}.fmu"
    return build_fmu(srcs, xml, model, out, fmi_version, include_sources=False, defines={"DISABLE_PREFIX": "1"})
