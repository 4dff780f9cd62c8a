"""The project's error types. Every error a user can cause is a QuadflowError that names where it happened."""
from __future__ import annotations


class QuadflowError(Exception):
    """A user-facing error: message plus optional file, line, block and what was expected.

    ``str(err)`` gives one line: ``file:line: block 'name': message``.
    """

    def __init__(self, message: str, *, file: str | None = None, line: int | None = None,
                 block: str | None = None):
        super().__init__(message)
        self.message = message
        self.file = file
        self.line = line
        self.block = block

    def located(self, *, file=None, line=None, block=None) -> "QuadflowError":
        """Fill in location fields that are still empty and return self (for re-raising). A line is a line of
        its file: it is filled only with the file, or when the error already names that same file (an error
        about another file, a .fis or a table named by the diagram, does not take the diagram's line)."""
        if self.line is None and (self.file is None or file is None or str(file) == str(self.file)):
            self.line = line
        if self.file is None:
            self.file = file
        if self.block is None:
            self.block = block
        return self

    def __str__(self) -> str:
        where = ""
        if self.file:
            where = str(self.file)
            if self.line:
                where += f":{self.line}"
            where += ": "
        who = f"block '{self.block}': " if self.block else ""
        return f"{where}{who}{self.message}"


class DiagramError(QuadflowError):
    """The YAML diagram is malformed: unknown type, port, bad connection, include cycle, ..."""


class ParameterError(QuadflowError):
    """A block or diagram parameter is missing, mistyped or out of range."""


class ExpressionError(ParameterError):
    """A parameter expression is invalid or uses something outside the safe whitelist."""


class CompileError(QuadflowError):
    """The diagram cannot be turned into a plan: shape mismatch, algebraic loop, unconnected input, ..."""


class SimulationError(QuadflowError):
    """The run stopped: a NaN, a block's error, a singularity. Carries the simulated time."""

    def __init__(self, message: str, *, time: float | None = None, **kw):
        super().__init__(message, **kw)
        self.time = time

    def __str__(self) -> str:
        base = super().__str__()
        return f"{base} (at t = {self.time:.6g} s)" if self.time is not None else base


class FMUError(QuadflowError):
    """An FMU could not be loaded, instantiated or stepped."""
