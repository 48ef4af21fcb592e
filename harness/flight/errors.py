"""Typed errors of the flying harness."""

from __future__ import annotations

from encounters.errors import InputError

DIVERGED_REASONS = ("nan", "ground", "stall")


class Diverged(RuntimeError):
    """The ownship left the flyable envelope: NaN state, ground contact or a stall.

    ``reason`` is one of "nan", "ground", "stall"; ``time_s`` the simulation time it was seen.
    """

    def __init__(self, reason: str, detail: str = "", time_s: float = float("nan")) -> None:
        if reason not in DIVERGED_REASONS:
            raise ValueError(f"reason: {reason!r} is not one of {DIVERGED_REASONS}")
        self.reason = reason
        self.detail = detail
        self.time_s = time_s
        super().__init__(f"ownship diverged ({reason}) at t={time_s:.2f} s: {detail}")


class TrimFailed(RuntimeError):
    """No trimmed straight-and-level flight at the requested airspeed and altitude."""


class AircraftDataError(RuntimeError):
    """An aircraft model lacks, or mis-states, data the ownship needs to trim and fly it.

    ``model`` is the model's name, ``path`` its XML file, ``prop`` the JSBSim property the
    data shows up in (``metrics/Sw-sqft``, ``ap/course-cmd-rad``, ...), ``problem`` what is
    wrong with it.
    """

    def __init__(self, model: str, path: str, prop: str, problem: str) -> None:
        self.model = model
        self.path = path
        self.prop = prop
        self.problem = problem
        where = f"{prop}: " if prop else ""
        super().__init__(f"aircraft {model!r} ({path}): {where}{problem}")


class FlightParameterError(InputError):
    """A parameter of the flight code (an ownship, path manager, guidance or mission
    argument) is outside its domain: ``source`` is the class or function, ``field`` the
    parameter. An `InputError`, so the command line reports it as bad input."""

    @property
    def parameter(self) -> str:
        return self.field


class FlightConfigError(ValueError):
    """A setting of the flown loop (LoopConfig, SurveillanceConfig, the equipage) outside its
    domain. ``field`` names it, ``problem`` says what is wrong; the message is
    "field: problem"."""

    def __init__(self, field: str, problem: str) -> None:
        self.field = field
        self.problem = problem
        super().__init__(f"{field}: {problem}")


class DaidalusUnavailable(InputError):
    """The `daidalus` equipage cannot run here: Java or JPype is missing, or the JVM did not
    start. ``field`` is what is missing ("java", "jpype", "jvm"), ``install`` what to install;
    the message is one line, "daidalus: field: problem" (an `InputError`, so the command line
    prints it and exits 2)."""

    def __init__(self, field: str, problem: str, install: str) -> None:
        self.install = install
        super().__init__("daidalus", field, f"{problem}; install it: {install}")
