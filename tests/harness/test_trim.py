"""The trim reads the aircraft from JSBSim: every test loads a model and trims it in JSBSim.

Copies of aircraft/ with one datum changed show that the initial guess follows the model's
data (a heavier Aerosonde starts from, and trims at, a higher alpha) and that a model the
ownship cannot trim or command is refused with an `AircraftDataError` naming the property.
"""

from __future__ import annotations

import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from aircraft import AIRCRAFT_DIR
from harness.flight.errors import AircraftDataError, TrimFailed
from harness.flight.ownship import Ownship
from harness.flight.trim import FT, TOLERANCE

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

G = 9.80665
XML = AIRCRAFT_DIR / "aerosonde" / "aerosonde.xml"
START = (0.0, 0.0, -200.0)


def aircraft_copy(tmp_path: Path, name: str, old: str, new: str) -> Path:
    """The aerosonde's folder copied to tmp_path/aircraft/`name`, the model renamed `name`,
    `old` -> `new` once; the folder of aircraft/ it is in."""
    root = tmp_path / "aircraft"
    shutil.copytree(AIRCRAFT_DIR / "aerosonde", root / name)
    text = XML.read_text()
    assert text.count(old) == 1, f"{old!r} is not once in {XML}"
    (root / name / "aerosonde.xml").unlink()
    (root / name / f"{name}.xml").write_text(text.replace(old, new))
    return root


def xml_value(path: str) -> float:
    node = ET.parse(XML).getroot().find(path)
    assert node is not None and node.text is not None
    return float(node.text)


def lift_coefficient(alpha: float) -> float:
    fn = ET.parse(XML).getroot().find(".//function[@name='aero/force/lift-alpha']//tableData")
    assert fn is not None and fn.text is not None
    table = np.array([float(v) for v in fn.text.split()]).reshape(-1, 2)
    return float(np.interp(alpha, table[:, 0], table[:, 1]))


def test_the_guess_is_the_model_s_data() -> None:
    trim = Ownship(START, 0.0, 22.0).trim
    assert trim.guess is not None
    aero = trim.guess.aero
    # the lift and moment probed in JSBSim are the XML's: the lift table, the pitch function
    assert aero.cl0 == pytest.approx(lift_coefficient(0.0), rel=1e-12)
    assert aero.cl_alpha == pytest.approx((lift_coefficient(0.05) - lift_coefficient(0.0)) / 0.05)
    assert aero.cm0 == pytest.approx(0.0135, rel=1e-12)
    assert aero.cm_alpha == pytest.approx(-2.74, rel=1e-12)
    assert aero.cm_elevator == pytest.approx(-0.99 * 0.7854, rel=1e-12)  # per unit cmd-norm
    assert aero.weight_lbs * 4.4482216152605 == pytest.approx(11.0 * G, rel=1e-12)
    assert aero.wing_area_sqft * FT**2 == pytest.approx(xml_value(".//metrics/wingarea"))
    # and the trim is a trim: every residual inside its tolerance, in level flight
    assert np.all(np.abs(trim.residuals) < TOLERANCE)
    assert trim.pitch_rad == pytest.approx(trim.alpha_rad, abs=1e-9)


@pytest.mark.parametrize("airspeed_mps", [22.0, 25.0])
def test_a_heavier_copy_starts_from_and_trims_at_its_own_alpha(
    tmp_path: Path, airspeed_mps: float
) -> None:
    mass = '<emptywt unit="KG"> 11.0 </emptywt>'
    root = aircraft_copy(tmp_path, "heavy", mass, mass.replace("11.0", "14.0"))
    base = Ownship(START, 0.0, airspeed_mps).trim
    heavy = Ownship(START, 0.0, airspeed_mps, aircraft=root / "heavy").trim
    assert base.guess is not None and heavy.guess is not None
    assert heavy.guess.aero.weight_lbs == pytest.approx(base.guess.aero.weight_lbs * 14.0 / 11.0)
    # the guess carries 14 kg: CL = m g / (q S) at the sea-level density it starts from
    q_s = 0.5 * 1.225 * airspeed_mps**2 * xml_value(".//metrics/wingarea")
    assert heavy.guess.cl_required == pytest.approx(14.0 * G / q_s, rel=1e-4)
    assert heavy.guess.alpha_rad > base.guess.alpha_rad + 0.01
    assert np.all(np.abs(heavy.residuals) < TOLERANCE)
    assert heavy.alpha_rad > base.alpha_rad + 0.01
    assert heavy.throttle_norm > base.throttle_norm  # more lift, more induced drag
    assert heavy.airspeed_mps == pytest.approx(airspeed_mps, abs=1e-6)


def test_a_copy_flies_like_the_original(tmp_path: Path) -> None:
    """The same data from another folder: the same trim and the same flight, bit for bit."""
    root = aircraft_copy(tmp_path, "twin", "<author>wellclear</author>", "<author>twin</author>")
    a = Ownship(START, 0.3, 22.0)
    b = Ownship(START, 0.3, 22.0, aircraft=root / "twin")
    assert a.trim == b.trim
    a.command(course_rad=1.0)
    b.command(course_rad=1.0)
    a.run(10.0)
    b.run(10.0)
    assert a.state == b.state


@pytest.mark.parametrize(
    ("old", "new", "prop"),
    [
        # no wing: no lift coefficient to start from
        (
            '<wingarea unit="M2"> 0.55 </wingarea>',
            '<wingarea unit="M2"> 0.0 </wingarea>',
            "metrics/Sw-sqft",
        ),
        # no chord: no moment coefficient
        ('<chord unit="M"> 0.18994 </chord>', '<chord unit="M"> 0.0 </chord>', "metrics/cbarw-ft"),
        # the elevator moves nothing: no elevator to trim with
        ("<value> -0.99 </value>", "<value> 0.0 </value>", "moments/m-aero-lbsft"),
        # a lift that falls with alpha near 0 (the table's slope reversed)
        ("0.050    0.5105", "0.050   -0.0505", "forces/fwz-aero-lbs"),
        # a model without the autopilot: the ownship would fly it uncommanded
        ('<system file="aerosonde_autopilot"/>', "", "ap/engage"),
    ],
)
def test_a_model_without_what_the_trim_needs_is_refused(
    tmp_path: Path, old: str, new: str, prop: str
) -> None:
    root = aircraft_copy(tmp_path, "broken", old, new)
    with pytest.raises(AircraftDataError) as info:
        Ownship(START, 0.0, 22.0, aircraft=root / "broken")
    assert info.value.prop == prop
    assert info.value.model == "broken"
    assert str(root / "broken" / "broken.xml") in str(info.value)
    assert f": {prop}: " in str(info.value)


@pytest.mark.parametrize(
    ("old", "new"),
    [
        ("<metrics>", "<metrics"),  # XML that does not parse
        ('<system file="aerosonde_autopilot"/>', '<system file="no_autopilot"/>'),  # missing file
    ],
)
def test_a_model_jsbsim_cannot_load_is_refused(tmp_path: Path, old: str, new: str) -> None:
    root = aircraft_copy(tmp_path, "broken", old, new)
    with pytest.raises(AircraftDataError, match=r"^aircraft 'broken' \(.*\): JSBSim could not"):
        Ownship(START, 0.0, 22.0, aircraft=root / "broken")


def test_no_trim_names_the_airspeed_and_the_residuals() -> None:
    with pytest.raises(TrimFailed, match=r"no trim at 22.0 m/s: .*residuals \[") as info:
        Ownship((0.0, 0.0, -25_000.0), 0.0, 22.0)  # thin air: no level flight at 22 m/s
    residuals = str(info.value).rpartition("residuals ")[2]
    assert any(abs(float(r)) > 1e-3 for r in residuals.strip("[]").split(","))


@pytest.mark.parametrize(
    ("heading_rad", "wind_ned"), [(1.0, (0.0, 0.0, 0.0)), (-2.5, (4.0, -3.0, 0.0))]
)
def test_trims_at_any_heading_and_wind(
    heading_rad: float, wind_ned: tuple[float, float, float]
) -> None:
    """Level flight through the air mass at the airspeed; the same arguments, the same trim.
    (Not the same trim as heading north in calm air: JSBSim's Earth rotates, and flying east
    at 22 m/s changes the lift needed by ~3e-4 g.)"""
    ship = Ownship(START, heading_rad, 22.0, wind_ned=wind_ned)
    trim = ship.trim
    assert np.all(np.abs(trim.residuals) < TOLERANCE)
    assert trim.airspeed_mps == pytest.approx(22.0, abs=1e-6)
    assert trim.pitch_rad == pytest.approx(trim.alpha_rad, abs=1e-9)
    assert ship.state.velocity_ned[2] == pytest.approx(0.0, abs=1e-9)
    assert Ownship(START, heading_rad, 22.0, wind_ned=wind_ned).trim == trim
