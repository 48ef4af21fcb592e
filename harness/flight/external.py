"""An equipage whose logic runs in another process: JSON lines over its stdin and stdout.

The protocol (docs/external-protocol.md) is request/answer in lock step, one JSON object a
line each way: ``hello`` when the process starts, ``reset`` before each encounter's first
update, ``update`` at each surveillance update, answered by a ``decision``: the same
`planner.Decision` a Python planner gives. The harness ends the process by closing its
stdin (the process reads EOF and exits).

One process serves the planners of one equipage in a worker process, one encounter at a
time: a planner takes an idle process (or starts one) at its first update and gives it back
when it is garbage collected, so a batch worker flying one encounter after another starts it
once. A crash, a hang, malformed output, a wrong schema or an answer later than the timeout
raises `ExternalPlannerError` (the loop makes it a ``planner_error`` row) naming the problem
and the last lines of the command's stderr; the process is killed then (its whole process
group), and the next encounter starts a new one. The process is also ended when the worker
exits (atexit), and on Linux killed by the kernel when the worker dies without exiting
(PR_SET_PDEATHSIG: a worker stopped by SIGTERM or SIGKILL runs no atexit).

This module is the planner; the processes are external_process's, the settings (an
``[equipage.NAME]`` table) external_settings's, the messages external_messages's.
"""

from __future__ import annotations

import math
import time
import weakref
from collections.abc import Sequence
from dataclasses import asdict
from typing import TYPE_CHECKING, Any

from harness.flight.errors import FlightConfigError
from harness.flight.external_messages import Failed as _Failed
from harness.flight.external_messages import decision as _decision
from harness.flight.external_messages import update_message as _update_message
from harness.flight.external_process import ExternalPlannerError, close_all
from harness.flight.external_process import Process as _Process
from harness.flight.external_process import acquire as _acquire
from harness.flight.external_process import pool_key as _key
from harness.flight.external_process import release as _release
from harness.flight.external_settings import ExternalSettings
from harness.flight.external_settings import configure as configure
from harness.flight.surveillance import Observation
from planner import Decision
from planner.avoidance import OwnshipMotion, Vec3

if TYPE_CHECKING:
    from harness.flight.config import LoopConfig

__all__ = [
    "PROTOCOL_VERSION",
    "ExternalPlanner",
    "ExternalPlannerError",
    "ExternalSettings",
    "build_external",
    "close_all",
]

PROTOCOL_VERSION = 1


def build_external(name: str, settings: ExternalSettings, loop: LoopConfig) -> ExternalPlanner:
    """The planner of the external equipage `name`, flown with `loop` (one per encounter, as
    the loop builds its planners; the process behind it is shared, see the module doc)."""
    return ExternalPlanner(name, settings, loop)


def _settings_message(
    name: str, settings: ExternalSettings, loop: LoopConfig, sensor_range_m: float
) -> dict[str, Any]:
    """The loop's settings a planner may need (the ``settings`` object of hello and reset)."""
    from encounters.types import NMAC_VOLUME, WELL_CLEAR_VOLUME

    aircraft = loop.aircraft
    if aircraft is None:
        from aircraft.data import load_aircraft

        aircraft = load_aircraft()
    surveillance = asdict(loop.surveillance)
    if surveillance["range_m"] is None:
        surveillance["range_m"] = sensor_range_m
    return {
        "equipage": name,
        "aircraft": {
            "name": aircraft.name,
            "source": aircraft.source,
            "limits": asdict(aircraft.limits),
        },
        "nmac": {"horizontal_m": NMAC_VOLUME.horizontal_m, "vertical_m": NMAC_VOLUME.vertical_m},
        "well_clear": {
            "horizontal_m": WELL_CLEAR_VOLUME.horizontal_m,
            "vertical_m": WELL_CLEAR_VOLUME.vertical_m,
        },
        "surveillance": surveillance,
        "guidance_rate_hz": loop.guidance_rate_hz,
        "options": settings.options_dict(),
    }


class ExternalPlanner:
    """A `harness.flight.planners.Planner` whose logic answers over JSON lines (the module
    doc, docs/external-protocol.md). `last_round_trip_s` is the wall time of the last
    update's request and answer."""

    def __init__(self, name: str, settings: ExternalSettings, loop: LoopConfig) -> None:
        if not isinstance(name, str) or not name:
            raise FlightConfigError("equipage", f"must be a non-empty name, got {name!r}")
        self.name = name
        self.settings = settings
        self.sensor_range_m = (
            settings.sensor_range_m
            if settings.sensor_range_m is not None
            else loop.planner.sensor_range_m
        )
        self._message = _settings_message(name, settings, loop, self.sensor_range_m)
        self._key = _key(name, settings)
        self._proc: _Process | None = None
        self._finalizer: weakref.finalize[Any, Any] | None = None
        self._last_time_s = -math.inf
        self._updates = 0  # since the last reset
        self.last_round_trip_s = math.nan

    def __getstate__(self) -> dict[str, Any]:
        """Pickled (sent to a worker) without its process: the copy starts or takes one of
        its worker's."""
        state = dict(self.__dict__)
        state.update(_proc=None, _finalizer=None, _last_time_s=-math.inf, _updates=0)
        return state

    @property
    def pid(self) -> int | None:
        """The process this planner is flying with (None before its first update)."""
        return self._proc.pid if self._proc is not None else None

    def update(
        self,
        time_s: float,
        ownship: OwnshipMotion,
        tracks: Sequence[Observation],
        w_s: Vec3,
        w_f: Vec3,
    ) -> Decision:
        proc = self._proc
        try:
            if proc is None or not proc.alive() or time_s <= self._last_time_s:
                proc = self._reset()
            self._last_time_s = time_s
            self._updates += 1
            what = f"update {self._updates} (t = {time_s:g} s)"
            request = _update_message(time_s, ownship, tracks, w_s, w_f)
            start = time.perf_counter()
            answer = proc.call(request, self.settings.timeout_s, what)
            self.last_round_trip_s = time.perf_counter() - start
            return _decision(answer, what, self.last_round_trip_s)
        except _Failed as exc:
            raise self._fail(str(exc)) from None

    def _reset(self) -> _Process:
        """A process to fly a new encounter with: ours (a time gone back: the encounter
        changed), an idle one, or a new one (hello); then a reset."""
        proc = self._proc
        if proc is None or not proc.alive():
            self._drop()
            proc = _acquire(self._key, self._start)
            self._proc = proc
            self._finalizer = weakref.finalize(self, _release, self._key, proc)
        proc.trim_stderr()
        proc.call(
            {"type": "reset", "settings": self._message},
            self.settings.startup_timeout_s,
            "the reset",
        )
        self._updates = 0
        return proc

    def _start(self) -> _Process:
        proc = _Process(self.name, self.settings)
        self._proc = proc
        answer = proc.call(
            {
                "type": "hello",
                "protocol": PROTOCOL_VERSION,
                "equipage": self.name,
                "settings": self._message,
            },
            self.settings.startup_timeout_s,
            "the hello",
        )
        if answer.get("protocol") != PROTOCOL_VERSION:
            raise _Failed(
                f"wrong schema: the hello answer speaks protocol "
                f"{answer.get('protocol')!r}, the harness {PROTOCOL_VERSION}"
            )
        proc.info = answer
        return proc

    def _drop(self) -> None:
        if self._finalizer is not None:
            self._finalizer.detach()
            self._finalizer = None
        self._proc = None

    def _fail(self, problem: str) -> ExternalPlannerError:
        proc = self._proc
        tail: list[str] = []
        if proc is not None:
            tail = proc.kill(self.settings.stderr_lines)
        self._drop()
        self._last_time_s = -math.inf
        return ExternalPlannerError(self.name, self.settings.command, problem, tail)
