"""Placeholder: a block that stands where an imported model holds something quadflow cannot run (an S-Function,
a MATLAB Function, a Stateflow chart, a block type with no quadflow twin). It keeps the block's place, name,
port counts and wires in the diagram, so that nothing is dropped, and refuses to be compiled: ``quadflow
check`` and ``quadflow run`` stop at it with the block's Simulink path and what it is. Replace it with a
quadflow block (``quadflow import --map NAME=Type``) or by hand."""
from __future__ import annotations

from quadflow.blocks.core.base import Param, register
from quadflow.blocks.core.errors import ParameterError
from quadflow.blocks.core.kernel import KernelBlock, Kernels


@register(category="sinks")
class Placeholder(KernelBlock):
    """Stands for an imported block quadflow cannot run (an S-Function, MATLAB Function, Stateflow chart or unknown
    block); always refused, with its Simulink path and what it is."""

    params = (Param("simulink_path", "str", default="", doc="the block's full path in the Simulink model"),
              Param("what", "str", default="", doc="what the block is (its Simulink block type, S-Function name)"),
              Param("reason", "str", default="", doc="why it was not translated"),
              Param("inputs", "int", default=0, minimum=0, doc="number of inputs in1..inN (Simulink's ports)"),
              Param("outputs", "int", default=0, minimum=0, doc="number of outputs out1..outN"))
    default_sample_time = None
    kernels = Kernels()

    def configure(self):
        what = self.what or "an untranslated block"
        path = self.simulink_path or "(no Simulink path given)"
        why = f" ({self.reason})" if self.reason else ""
        raise ParameterError(f"Simulink block '{path}' is {what}, which quadflow cannot run{why}: substitute a "
                             f"quadflow block for it (quadflow import --map NAME=Type) or replace it by hand")
