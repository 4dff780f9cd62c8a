"""The kernel translator (Python to C), used by the FMU export: it lives in quadflow.runner.compiled.ctranslate, shared
with the compiled engine; this module keeps the FMU's import path."""
from quadflow.runner.compiled.ctranslate.translate import (CFunction, CModule, CodegenError, Tup,  # noqa: F401
                                                  flat_size, layout, translate, translate_source)
