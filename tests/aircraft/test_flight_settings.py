"""aircraft.toml's [flight]: the rate and integrators JSBSim flies the aircraft with (chosen by
the error budget, docs/error-budget.md), every key checked, and what the Ownship and the loop
do with them."""

from __future__ import annotations

from pathlib import Path

import pytest

from aircraft.data import (
    INTEGRATOR_KEYS,
    AircraftFileError,
    load_aircraft,
    shipped_aircraft,
)
from harness.flight.config import LoopConfig
from harness.flight.errors import FlightConfigError
from tests.aircraft.test_aircraft_data import AEROSONDE, copy

REQUIRED = [
    "flight",
    "flight.rate_hz",
    "flight.integrators",
    *(f"flight.integrators.{k}" for k in INTEGRATOR_KEYS),
]

BAD = {
    "flight.rate_hz": [
        (10.0, "is outside [20, 10000]"),
        ("60", "expected a number"),
        (float("inf"), "must be finite"),
    ],
    "flight.integrators.rate_rotational": [
        (0, "is outside [1, 9]"),
        (7, "integrates only the attitude"),
    ],
    "flight.integrators.rate_translational": [
        (10, "is outside [1, 9]"),
        (3.0, "expected an integer"),
    ],
    "flight.integrators.position_rotational": [(True, "expected an integer")],
    "flight.integrators.position_translational": [(8, "integrates only the attitude")],
    "flight.measured.date": [("25 Dec", "expected YYYY-MM-DD")],
    "flight.measured.commit": [("HEAD", "expected a git commit")],
    "flight.measured.position_m": [(-1.0, "is outside [0, inf]")],
    "flight.measured.verdicts_differing": [(0.5, "expected an integer")],
    "flight.measured.reference": [("", "expected a non-empty string")],
    "flight.measured.equipped_position_m": [("1", "expected a number")],
}


@pytest.mark.parametrize("dotted", REQUIRED)
def test_the_rate_and_the_integrators_are_required(tmp_path: Path, dotted: str) -> None:
    folder = copy(tmp_path, **{dotted: None})
    with pytest.raises(AircraftFileError) as info:
        load_aircraft(folder)
    assert str(info.value) == f"{folder / 'aircraft.toml'}: {dotted}: missing key"


@pytest.mark.parametrize(
    ("dotted", "value", "problem"), [(d, v, p) for d, cases in BAD.items() for v, p in cases]
)
def test_every_flight_key_is_checked(
    tmp_path: Path, dotted: str, value: object, problem: str
) -> None:
    folder = copy(tmp_path, **{dotted: value})
    with pytest.raises(AircraftFileError) as info:
        load_aircraft(folder)
    assert str(info.value).startswith(f"{folder / 'aircraft.toml'}: {dotted}: "), info.value
    assert problem in info.value.problem, info.value
    assert len(str(info.value).splitlines()) == 1


def test_the_measurement_is_optional_and_unknown_keys_are_refused(tmp_path: Path) -> None:
    unmeasured = load_aircraft(copy(tmp_path, "a", **{"flight.measured": None}))
    assert unmeasured.flight.measured is None
    folder = copy(tmp_path, "b", **{"flight.integrators.rate_rotationnal": 3})
    with pytest.raises(AircraftFileError, match=r"flight\.integrators\.rate_rotationnal: unknown"):
        load_aircraft(folder)


@pytest.mark.parametrize("name", shipped_aircraft())
def test_each_shipped_aircraft_records_its_choice_and_its_measured_error(name: str) -> None:
    flight = load_aircraft(name).flight
    measured = flight.measured
    assert measured is not None, "the shipped aircraft's choice is measured"
    # the budget (docs/error-budget.md) the choice was measured to meet: unequipped, the
    # position and separation; on every flight, the verdicts
    assert measured.position_at_cpa_m <= 1.0 and measured.position_m <= 3.0
    assert measured.min_separation_m <= 0.5 and measured.verdicts_differing == 0
    assert 20.0 <= flight.rate_hz <= 1000.0


def test_the_loop_steps_at_the_aircraft_s_rate_unless_the_config_sets_one(tmp_path: Path) -> None:
    slow = load_aircraft(copy(tmp_path, "slow", **{"flight.rate_hz": 40.0}))
    assert LoopConfig(aircraft=slow).flight_dt_s == 1.0 / 40.0
    assert LoopConfig(aircraft=slow).to_dict()["dt_s"] == 1.0 / 40.0  # the manifest's
    assert LoopConfig(aircraft=slow, dt_s=0.01).flight_dt_s == 0.01
    assert LoopConfig().flight_dt_s == load_aircraft().flight.dt_s
    # the guidance rate must divide the aircraft's rate
    with pytest.raises(FlightConfigError, match="guidance_rate_hz: must divide 40 Hz"):
        LoopConfig(aircraft=slow, guidance_rate_hz=30.0)


@pytest.mark.slow  # builds a JSBSim executive
def test_the_ownship_flies_the_aircraft_s_rate_and_integrators(tmp_path: Path) -> None:
    from harness.flight.ownship import Ownship

    folder = copy(
        tmp_path,
        "ab",
        **{
            "flight.rate_hz": 200.0,
            "flight.integrators.rate_rotational": 9,
            "flight.integrators.position_rotational": 7,
        },
    )
    with Ownship((0.0, 0.0, -200.0), 0.0, 22.0, aircraft=folder) as ship:
        assert ship.dt_s == 1.0 / 200.0
        assert ship.get("simulation/dt") == pytest.approx(1.0 / 200.0)
        got = [ship.get("simulation/integrator/" + k.replace("_", "/")) for k in INTEGRATOR_KEYS]
        assert got == [
            9.0,
            *load_aircraft(AEROSONDE).flight.integrators[1:2],
            7.0,
            load_aircraft(AEROSONDE).flight.integrators[3],
        ]
        ship.run(1.0)
        assert ship.state.time_s == pytest.approx(1.0)
    with Ownship((0.0, 0.0, -200.0), 0.0, 22.0, aircraft=folder, dt_s=0.01) as ship:
        assert ship.dt_s == 0.01


GUIDANCE_RATE_HZ = 20.0  # the path manager's rate (docs/guidance.md)


@pytest.mark.parametrize("name", shipped_aircraft())
def test_the_guidance_channel_runs_at_20_hz_at_the_aircrafts_rate(name: str) -> None:
    """The channel's execrate is fixed in the autopilot file; the aircraft's rate is not: a rate
    changed without its execrate would fly the path manager at another rate."""
    import xml.etree.ElementTree as ET

    aircraft = load_aircraft(name)
    channels = [
        ch
        for f in sorted((aircraft.folder / "Systems").glob("*.xml"))
        for ch in ET.parse(f).getroot().iter("channel")
        if ch.get("name") == "AP guidance"
    ]
    assert len(channels) == 1, f"{name}: {len(channels)} guidance channels"
    execrate = int(channels[0].get("execrate", "1"))
    assert aircraft.flight.rate_hz / execrate == GUIDANCE_RATE_HZ, (
        f"{name}: {aircraft.flight.rate_hz:g} Hz / execrate {execrate}"
    )
