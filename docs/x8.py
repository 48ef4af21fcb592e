"""Writes docs/x8.md: the Skywalker X8 (aircraft/x8/) flown in JSBSim, against its reference.

    python docs/x8.py        # ~10 s

Every "JSBSim" figure is measured on aircraft/x8/x8.xml flown by harness.flight.ownship.Ownship
(or, for the lift, evaluated by JSBSim at fixed alphas); every "reference" figure is computed by
tests/aircraft/oracles/x8_reference.py from Gryte et al.'s (2018) published coefficients.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from harness.flight import maneuvers  # noqa: E402
from harness.flight.ownship import Ownship  # noqa: E402
from tests.aircraft.oracles import x8_reference as ref  # noqa: E402

ALTITUDE_M = 200.0
TRIM_SPEEDS = (16.0, 18.0, 22.0, 25.0, 28.0)


def ship(airspeed_mps: float) -> Ownship:
    return Ownship((0.0, 0.0, -ALTITUDE_M), 0.0, airspeed_mps, aircraft="x8")


def trim_table() -> list[str]:
    out = [
        "| airspeed | alpha JSBSim / ref | elevator JSBSim / ref | throttle JSBSim / ref "
        "| thrust (= drag) | power T V |",
        "|---|---|---|---|---|---|",
    ]
    for v in TRIM_SPEEDS:
        s = ship(v)
        t, r = s.trim, ref.trim(v, altitude_m=ALTITUDE_M)
        thrust = s.get("fcs/motor-thrust-n")
        s.close()
        out.append(
            f"| {v:g} m/s | {math.degrees(t.alpha_rad):.2f} / {math.degrees(r.alpha_rad):.2f} deg "
            f"| {math.degrees(t.elevator_rad):.2f} / {math.degrees(r.elevator_rad):.2f} deg "
            f"| {t.throttle_norm:.4f} / {r.throttle_norm:.4f} | {thrust:.2f} N "
            f"| {thrust * v:.0f} W |"
        )
    return out


def flown_turn(airspeed_mps: float, bank_rad: float) -> tuple[float, float]:
    """(turn rate rad/s, mean sideslip rad) of the autopilot holding bank_rad, 10 s to 25 s."""
    r = maneuvers.steady_turn("x8", airspeed_mps, bank_rad)
    return maneuvers.turn_rate(r), float(r[r[:, 0] >= 10.0, 3].mean())


def altitude_step(airspeed_mps: float, step_m: float) -> dict[str, float]:
    """The autopilot's altitude step from the level trim: 10-90 % rise, overshoot, airspeed."""
    r = maneuvers.step_response("x8", airspeed_mps, altitude_m=ALTITUDE_M + step_m, seconds=60.0)
    rise = (r[:, 4] - ALTITUDE_M) / step_m
    t10, t90 = r[np.argmax(rise >= 0.1), 0], r[np.argmax(rise >= 0.9), 0]
    return {
        "t90": float(t90),
        "rise": float(t90 - t10),
        "overshoot": float(100.0 * max(0.0, rise.max() - 1.0)),
        "airspeed": float(np.abs(r[:, 5] - airspeed_mps).max()),
        "climb": float(np.abs(r[:, 6]).max()),
    }


def course_step(airspeed_mps: float) -> dict[str, float]:
    """A 90 deg course change: time to 85 deg, overshoot, peak bank and sideslip."""
    r = maneuvers.step_response("x8", airspeed_mps, course_rad=math.pi / 2)
    course = np.degrees(r[:, 1])
    return {
        "t85": float(r[np.argmax(course >= 85.0), 0]),
        "overshoot": float(max(0.0, course.max() - 90.0)),
        "bank": float(np.degrees(np.abs(r[:, 2])).max()),
        "beta": float(np.degrees(np.abs(r[:, 3])).max()),
    }


def max_level_speed() -> float:
    """The fastest level flight, flown: the autopilot at full throttle, 60 s."""
    s = ship(28.0)
    s.command(airspeed_mps=45.0)
    s.run(60.0)
    v = s.state.airspeed_mps
    s.close()
    return v


def measured_trimmed_lift_maximum() -> tuple[float, float]:
    """(C_L, alpha) at the peak of JSBSim's lift with the elevator zeroing its pitching moment."""
    peak = maneuvers.trimmed_lift_maximum("x8")
    return peak.cl, peak.alpha_rad


def dutch_roll(airspeed_mps: float) -> tuple[float, float]:
    """(damping ratio, period s) of the reference's open-loop Dutch roll, linearised."""
    t = ref.trim(airspeed_mps, altitude_m=ALTITUDE_M)
    rho = ref.density(ALTITUDE_M)
    x0 = np.array(
        [
            airspeed_mps * math.cos(t.alpha_rad),
            0.0,
            airspeed_mps * math.sin(t.alpha_rad),
            0.0,
            0.0,
            0.0,
            0.0,
            t.pitch_rad,
        ]
    )
    controls = (t.elevator_rad, 0.0, t.throttle_norm)

    def f(x: np.ndarray) -> np.ndarray:
        p, q, r, phi, theta = x[3:8]
        phi_dot = p + math.tan(theta) * (q * math.sin(phi) + r * math.cos(phi))
        return np.array([*ref.derivatives(x, controls, rho), phi_dot])

    lateral = [1, 3, 5, 6]  # v, p, r, phi
    a = np.zeros((4, 4))
    for k, j in enumerate(lateral):
        h = np.zeros(8)
        h[j] = 1e-6
        a[:, k] = ((f(x0 + h) - f(x0 - h)) / 2e-6)[[1, 3, 5, 6]]
    ev = [e for e in np.linalg.eigvals(a) if e.imag > 1e-6]
    e = ev[0]
    return float(-e.real / abs(e)), float(2.0 * math.pi / e.imag)


def document() -> str:
    lines = [
        "# The Skywalker X8 (aircraft/x8/)",
        "",
        "Measured by `python docs/x8.py` at 200 m, 3.364 kg. JSBSim: aircraft/x8/x8.xml flown by",
        "the Ownship and its autopilot (aircraft/x8/Systems/x8_autopilot.xml); reference:",
        "tests/aircraft/oracles/x8_reference.py, Gryte et al. (2018)'s coefficients (the",
        "authors' x8_param.mat) in Beard & McLain's equations. tests/aircraft/test_x8.py holds",
        "the comparisons.",
        "",
        "## Level trim",
        "",
        *trim_table(),
        "",
    ]
    bank = math.radians(30.0)
    rate, beta = flown_turn(22.0, bank)
    turn = ref.trim(22.0, roll_rad=bank, altitude_m=ALTITUDE_M)
    coordinated = ref.G * math.tan(bank) / 22.0
    cl, alpha = measured_trimmed_lift_maximum()
    ref_cl, ref_alpha = ref.trimmed_lift_coefficient_max()
    rho = ref.density(ALTITUDE_M)
    vmax = max_level_speed()
    # full thrust = weight: 0.5 rho S_prop C_prop k (k - V) = m g
    v_tw = ref.K_MOTOR - ref.MASS_KG * ref.G / (0.5 * rho * ref.S_PROP * ref.C_PROP * ref.K_MOTOR)
    ref_vmax = ref.max_level_speed(ALTITUDE_M)
    lines += [
        "## Turn, stall, speed",
        "",
        "| quantity | JSBSim | reference |",
        "|---|---|---|",
        f"| 30 deg bank at 22 m/s: turn rate | {math.degrees(rate):.2f} deg/s "
        f"| {math.degrees(turn.turn_rate_rps):.2f} deg/s (coordinated: "
        f"{math.degrees(coordinated):.2f}) |",
        f"| that turn's sideslip (no rudder) | {math.degrees(beta):.2f} deg "
        f"| {math.degrees(turn.beta_rad):.2f} deg |",
        f"| trimmed C_L,max (alpha) | {cl:.4f} ({alpha:.3f} rad) "
        f"| {ref_cl:.4f} ({ref_alpha:.4f} rad) |",
        f"| 1 g stall at 200 m | {ref.stall_speed(cl, rho):.2f} m/s "
        f"| {ref.stall_speed(ref_cl, rho):.2f} m/s |",
        f"| maximum level speed | {vmax:.1f} m/s (flown, full throttle) | {ref_vmax:.1f} m/s |",
        "",
        "## Climb and descent",
        "",
        "The motor is the authors' simulator's (T = 0.5 rho S_prop C_prop Vd (Vd - V),",
        "Vd = V + throttle (40 m/s - V), S_prop 0.1018 m^2): at full throttle its thrust exceeds",
        f"the weight below {v_tw:.1f} m/s, so the X8 has no steady full-throttle climb there; the",
        "autopilot limits the climb to 5 m/s (aircraft/x8/aircraft.toml). At idle the propeller",
        "gives neither thrust nor drag, so the descent limit is the glide's sink.",
        "",
        "| airspeed | full-throttle thrust / weight | climb at half throttle | idle glide sink |",
        "|---|---|---|---|",
    ]
    weight = ref.MASS_KG * ref.G
    for v in (16.0, 22.0, 28.0):
        tw = ref.thrust(1.0, v, rho) / weight
        half = ref.climb_rate(v, ALTITUDE_M, throttle=0.5)
        sink = -ref.climb_rate(v, ALTITUDE_M, throttle=0.0)
        lines.append(f"| {v:g} m/s | {tw:.2f} | {half:.2f} m/s | {sink:.2f} m/s |")
    lines += [
        "",
        "## The autopilot",
        "",
        "| step | 90 % at | 10-90 % rise | overshoot | airspeed within | peak vertical speed |",
        "|---|---|---|---|---|---|",
    ]
    for v, dh in ((16.0, 50.0), (22.0, 50.0), (28.0, 50.0), (16.0, -50.0), (22.0, -50.0)):
        m = altitude_step(v, dh)
        lines.append(
            f"| {dh:+g} m at {v:g} m/s | {m['t90']:.2f} s | {m['rise']:.2f} s "
            f"| {m['overshoot']:.2f} % | {m['airspeed']:.2f} m/s | {m['climb']:.2f} m/s |"
        )
    lines += [
        "",
        "| 90 deg course change | 85 deg at | overshoot | peak bank | peak sideslip |",
        "|---|---|---|---|---|",
    ]
    for v in (16.0, 22.0, 28.0):
        c = course_step(v)
        lines.append(
            f"| at {v:g} m/s | {c['t85']:.2f} s | {c['overshoot']:.2f} deg "
            f"| {c['bank']:.2f} deg | {c['beta']:.2f} deg |"
        )
    zeta, period = dutch_roll(22.0)
    lines += [
        "",
        f"The published model's Dutch roll is unstable open loop (damping ratio {zeta:.3f},",
        f"period {period:.2f} s at 22 m/s, the reference linearised): the published inertia",
        "(Jxz 0.9343 kg m^2 against Jx 1.229) couples roll and yaw so that the aileron yaws",
        "the airframe as much as it rolls it; the autopilot damps it through the aileron",
        "(washed-out sideslip feedback), as the X8 has no rudder.",
        "",
    ]
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "x8.md")
    args = parser.parse_args()
    args.out.write_text(document())
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
