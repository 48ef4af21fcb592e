"""Typed errors of the flying harness."""

from __future__ import annotations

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
