"""The one error type for bad input: it names the file and the field."""

from __future__ import annotations


class InputError(ValueError):
    """Bad input in a file or an argument; the CLI prints it as one line and exits 2."""

    def __init__(self, source: str, field: str, problem: str) -> None:
        self.source = str(source)
        self.field = field
        self.problem = problem
        super().__init__(f"{self.source}: {field}: {problem}")
