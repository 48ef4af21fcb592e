"""The settings of an external-process equipage (harness.flight.external): the command and
its timeouts, read from an ``[equipage.NAME]`` table of a config file."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from harness.flight.errors import FlightConfigError
from harness.flight.external_messages import is_number as _is_number

__all__ = ["ExternalSettings", "configure"]


@dataclass(frozen=True)
class ExternalSettings:
    """An external-process equipage. Seconds and metres.

    command: the program and its arguments (run without a shell).
    timeout_s: each update must be answered within this (wall clock, from the request's
        first byte written to the answer's last read).
    startup_timeout_s: the ``hello`` and each ``reset`` must be answered within this (the
        process may load a runtime, a JVM, a model, at its start).
    sensor_range_m: how far the loop's surveillance reaches for this equipage; None: the
        local-level planner's (LoopConfig.planner.sensor_range_m).
    cwd: the process's working directory (None: the worker's).
    options: (key, value) pairs sent as the ``options`` object of ``hello`` and ``reset``,
        for the logic's own settings; values must be JSON (str, number, bool, lists, tables).
    stderr_lines: how many of stderr's last lines an error quotes.
    """

    command: tuple[str, ...]
    timeout_s: float = 1.0
    startup_timeout_s: float = 10.0
    sensor_range_m: float | None = None
    cwd: str | None = None
    options: tuple[tuple[str, Any], ...] = ()
    stderr_lines: int = 5

    def __post_init__(self) -> None:
        cmd = self.command
        if not (isinstance(cmd, tuple) and cmd and all(isinstance(a, str) for a in cmd) and cmd[0]):
            raise FlightConfigError("command", f"must be a non-empty list of strings, got {cmd!r}")
        for name in ("timeout_s", "startup_timeout_s"):
            value = getattr(self, name)
            if not (_is_number(value) and math.isfinite(value) and value > 0):
                raise FlightConfigError(name, f"must be a positive number, got {value!r}")
        r = self.sensor_range_m
        if r is not None and not (_is_number(r) and math.isfinite(r) and r > 0):
            raise FlightConfigError("sensor_range_m", f"must be a positive number, got {r!r}")
        if self.cwd is not None and not isinstance(self.cwd, str):
            raise FlightConfigError("cwd", f"must be a path, got {self.cwd!r}")
        if not (
            isinstance(self.stderr_lines, int)
            and not isinstance(self.stderr_lines, bool)
            and self.stderr_lines >= 0
        ):
            raise FlightConfigError(
                "stderr_lines", f"must be an integer >= 0, got {self.stderr_lines!r}"
            )
        try:
            keys = [k for k, _ in self.options]
            json.dumps(dict(self.options), allow_nan=False)
        except (TypeError, ValueError) as exc:
            raise FlightConfigError(
                "options", f"must be (key, value) pairs of JSON values: {exc}"
            ) from exc
        if not all(isinstance(k, str) for k in keys) or len(set(keys)) != len(keys):
            raise FlightConfigError("options", f"keys must be distinct strings, got {keys!r}")

    @classmethod
    def from_table(cls, table: Mapping[str, Any]) -> ExternalSettings:
        """The settings of a ``[equipage.NAME]`` table: ``command`` (a list of strings) and
        any of the other fields; ``options`` a table. An unknown key raises
        FlightConfigError naming it."""
        known = {
            "command",
            "timeout_s",
            "startup_timeout_s",
            "sensor_range_m",
            "cwd",
            "options",
            "stderr_lines",
        }
        for key in table:
            if key not in known:
                raise FlightConfigError(
                    str(key),
                    f"is not a setting of an external equipage (those are {sorted(known)})",
                )
        if "command" not in table:
            raise FlightConfigError("command", "is missing")
        kwargs = dict(table)
        command = kwargs.pop("command")
        if not isinstance(command, (list, tuple)):
            raise FlightConfigError("command", f"must be a list of strings, got {command!r}")
        options = kwargs.pop("options", {})
        if not isinstance(options, Mapping):
            raise FlightConfigError("options", f"must be a table, got {options!r}")
        return cls(tuple(command), options=tuple(options.items()), **kwargs)

    def options_dict(self) -> dict[str, Any]:
        return dict(self.options)


def configure(
    defaults: object, table: Mapping[str, Any], source: str, prefix: str
) -> ExternalSettings:
    """An ``[equipage.NAME]`` table with a ``command`` as settings (the registry's configure):
    a bad key or value is an InputError naming the file and prefix.key."""
    from encounters.errors import InputError

    try:
        return ExternalSettings.from_table(table)
    except FlightConfigError as exc:
        raise InputError(source, f"{prefix}.{exc.field}", exc.problem) from None
    except (TypeError, ValueError) as exc:
        raise InputError(source, prefix, str(exc)) from None
