"""NASA DAIDALUS v2.0.4 flown in process through JPype: the equipage `daidalus`.

DAIDALUS (Munoz et al., NASA Langley; the reference implementation of RTCA DO-365's detect
and avoid) ships here as its jar, its licence (NASA Open Source Agreement 1.3) and the
configurations the equipage offers, in harness/flight/daidalus_data/:

- "sUAS" (the default): the project's own, the 2000 ft / 250 ft well clear without time
  terms, its reasoning written beside each value (configurations/sUAS.conf);
- "DO_365B_no_SUM": NASA's DO-365B configuration without sensor uncertainty mitigation;
- a path to any DAIDALUS configuration file.

This module is what the equipage registry names (harness.equipages.BUILT_IN): the planner's
construction for a flight (`build_daidalus`), the manifest's record (`provenance`) and the
check that DAIDALUS runs here (`main`). Its parts:

- harness.flight.daidalus_java: the jar, the configurations, Java and JPype, and the JVM
  (started once per process, on the first update; a JVM does not survive a fork, and the
  batch's pool starts its workers by forkserver or spawn: each worker starts its own).
  Without Java or JPype, `require_daidalus` raises `DaidalusUnavailable`, one line naming
  what to install;
- harness.flight.daidalus_planner: the settings, the kinematic parameters and the planner
  that turns DAIDALUS's bands into decisions at each surveillance update (its docstring has
  the cycle).

`python -m harness.flight.daidalus [CONFIGURATION]` says whether DAIDALUS runs here.
"""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from encounters.errors import InputError
from harness.flight.daidalus_java import (
    CONFIGURATION_DIR,
    CONFIGURATIONS,
    DATA_DIR,
    INSTALL_JAVA,
    INSTALL_JPYPE,
    JAR,
    LICENCE,
    configuration_path,
    file_sha256,
    jar_version,
    java_executable,
    jvm,
    require_daidalus,
)
from harness.flight.daidalus_planner import (
    COUNTS,
    MANEUVERS,
    OWNSHIP_ID,
    DaidalusPlanner,
    DaidalusSettings,
    Kinematics,
    kinematics_for,
)
from harness.flight.errors import FlightConfigError
from planner.resolution import ResolutionConfig

if TYPE_CHECKING:
    from aircraft.data import Limits
    from harness.flight.config import LoopConfig

__all__ = [
    "CONFIGURATIONS",
    "CONFIGURATION_DIR",
    "COUNTS",
    "DATA_DIR",
    "INSTALL_JAVA",
    "INSTALL_JPYPE",
    "JAR",
    "LICENCE",
    "MANEUVERS",
    "OWNSHIP_ID",
    "DaidalusPlanner",
    "DaidalusSettings",
    "Kinematics",
    "build_daidalus",
    "configuration_path",
    "jar_version",
    "java_executable",
    "kinematics_for",
    "main",
    "provenance",
    "require_daidalus",
    "sensor_range",
]


def _limits(loop: LoopConfig) -> Limits:
    """The flown aircraft's limits (the default aircraft's when the loop names none)."""
    if loop.aircraft is not None:
        return loop.aircraft.limits
    from aircraft.data import load_aircraft

    return load_aircraft().limits


def _resolution_config(settings: DaidalusSettings, limits: Limits) -> ResolutionConfig:
    from harness.flight.config import resolver_limits

    return resolver_limits(
        ResolutionConfig(
            sensor_range_m=settings.sensor_range_m,
            threat_hold_s=settings.threat_hold_s,
            coast_s=settings.coast_s,
        ),
        limits,
    )


def sensor_range(settings: DaidalusSettings) -> float:
    """How far, m, the `daidalus` equipage needs to see (the registry's sensor_range)."""
    return settings.sensor_range_m


def build_daidalus(settings: DaidalusSettings, loop: LoopConfig) -> DaidalusPlanner:
    """The `daidalus` planner for one flight with `loop`'s aircraft. Checks that DAIDALUS can
    run (DaidalusUnavailable) and that the configuration exists (InputError); the JVM starts
    on the first update."""
    require_daidalus()
    path = configuration_path(settings.configuration)
    limits = _limits(loop)
    return DaidalusPlanner(
        settings, path, kinematics_for(limits), _resolution_config(settings, limits)
    )


def provenance(settings: DaidalusSettings, loop: LoopConfig) -> dict[str, Any]:
    """What a manifest records of `daidalus`: DAIDALUS's version, the jar's and the
    configuration's sha256, the settings and the kinematic parameters flown."""
    require_daidalus()
    path = configuration_path(settings.configuration)
    return {
        "daidalus_version": jar_version(),
        "jar_sha256": file_sha256(JAR),
        "licence": "NASA Open Source Agreement 1.3 (DAIDALUS2-NOSA.pdf)",
        "configuration": settings.configuration,
        "configuration_file": path.name,
        "configuration_sha256": file_sha256(path),
        "settings": dataclasses.asdict(settings),
        "kinematics": kinematics_for(_limits(loop)).to_dict(),
    }


def main(argv: Sequence[str] | None = None) -> int:
    """Say whether DAIDALUS runs here: start it with a configuration (default sUAS) and print
    its version; one line and exit 2 when Java or JPype is missing or the file is bad."""
    args = list(sys.argv[1:] if argv is None else argv)
    try:
        settings = DaidalusSettings(configuration=args[0] if args else "sUAS")
        path = configuration_path(settings.configuration)
        jpype = jvm()
        daa = jpype.JClass("gov.nasa.larcfm.ACCoRD.Daidalus")()
        if not daa.loadFromFile(str(path)) or daa.numberOfAlerters() < 1:
            raise InputError(str(path), "configuration", "DAIDALUS read no alerter from it")
        version = str(jpype.JClass("gov.nasa.larcfm.ACCoRD.DaidalusParameters").VERSION)
    except (InputError, FlightConfigError) as exc:
        print(f"wellclear: error: {exc}", file=sys.stderr)
        return 2
    print(
        f"DAIDALUS {version} runs here ({java_executable()}); configuration "
        f"{settings.configuration}: {path} (sha256 {file_sha256(path)[:12]})"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
