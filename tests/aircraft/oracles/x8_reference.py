"""The Skywalker X8 of Gryte et al. (2018) rebuilt in numpy, the reference for aircraft/x8/x8.xml.

K. Gryte, R. Hann, M. Alam, J. Rohac, T. A. Johansen, T. I. Fossen, "Aerodynamic modeling of
the Skywalker X8 fixed-wing unmanned aerial vehicle", ICUAS 2018: the coefficients as the
authors' parameter file x8_param.mat holds them (github.com/krisgry/x8), the paper's stall
blend (M 50, alpha_0 0.2670 rad), and the thrust model of the authors' simulator
(T = 0.5 rho S_prop C_prop Vd (Vd - V), Vd = V + dt (k_motor - V)); the equations of motion
are Beard & McLain's (2012) eqs. 3.14-3.17 with the stall blend of eqs. 4.9-4.10. The header
of aircraft/x8/x8.xml lists the same numbers and the choices the model adds (the post-stall
drag, the elevon travel). Pure numpy, no JSBSim: tests/aircraft/test_x8.py and docs/x8.py fly
the JSBSim model and compare it with this.

The X8 has no rudder, so a steady turn here leaves the sideslip free (it is what the trim
finds), where book's Aerosonde turn is coordinated by its rudder.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tests.aircraft.oracles import rigid_body
from tests.aircraft.oracles.rigid_body import (
    RHO_SL,
    G,
    RigidBody,
    density,
    solve_trim,
    steady_state,
    vertical_speed,
)

MASS_KG = 3.364
JX, JY, JZ, JXZ = 1.2290, 0.1702, 0.8808, 0.9343  # kg m^2; Beard's Jxz = integral of x z dm
S_M2, B_M, C_M = 0.75, 2.1, 0.3571
CL0, CLA, CLQ, CLDE = 0.0867, 4.0203, 3.87, 0.2781
CD0, CDA1, CDA2, CDB1, CDB2, CDDE = 0.0197, 0.0791, 1.0555, -0.0058, 0.1478, 0.0633
CM0, CMA, CMQ, CMDE = 0.0227, -0.4629, -1.3012, -0.2292
CY = {"beta": -0.2239, "p": -0.1374, "r": 0.0839, "da": 0.0433}
CL_ROLL = {"beta": -0.0849, "p": -0.4042, "r": 0.0555, "da": 0.1202}
CN = {"beta": 0.0283, "p": 0.0044, "r": -0.0720, "da": -0.0034}
M_BLEND, ALPHA0 = 50.0, 0.2670
S_PROP, C_PROP, K_MOTOR = 0.1018, 1.0, 40.0
ELEVON_MAX_RAD = 0.5236  # each elevon (aircraft/x8/x8.xml)

BODY = RigidBody(MASS_KG, JX, JY, JZ, JXZ)


def stall_blend(alpha: float) -> float:
    """sigma(alpha), Beard & McLain eq. 4.10 with the paper's M and alpha_0."""
    return rigid_body.stall_blend(alpha, M_BLEND, ALPHA0)


def lift_coefficient(alpha: float) -> float:
    """C_L(alpha), eq. 4.9: linear below the stall, a flat plate past it."""
    return rigid_body.blended_lift(alpha, CL0, CLA, M_BLEND, ALPHA0)


def drag_coefficient(alpha: float, beta: float, elevator: float) -> float:
    """The fitted polynomial in alpha blended to the flat plate, plus sideslip and elevator."""
    s = stall_blend(alpha)
    attached = CD0 + CDA1 * alpha + CDA2 * alpha * alpha
    return (
        (1.0 - s) * attached
        + s * 2.0 * math.sin(alpha) ** 2
        + CDB1 * beta
        + CDB2 * beta * beta
        + CDDE * elevator * elevator
    )


def thrust(throttle: float, va: float, rho: float) -> float:
    """The authors' thrust model, N."""
    vd = va + throttle * (K_MOTOR - va)
    return 0.5 * rho * S_PROP * C_PROP * vd * (vd - va)


@dataclass(frozen=True)
class Trim:
    """A steady state of the reference model: angles in rad, turn rate in rad/s."""

    airspeed_mps: float
    alpha_rad: float
    beta_rad: float
    pitch_rad: float
    roll_rad: float
    elevator_rad: float
    aileron_rad: float
    throttle_norm: float
    turn_rate_rps: float
    thrust_n: float


def derivatives(x: np.ndarray, controls: tuple[float, float, float], rho: float) -> np.ndarray:
    """(u', v', w', p', q', r') at x = (u, v, w, p, q, r, phi, theta), eqs. 3.14-3.17;
    controls (elevator rad, aileron rad, throttle)."""
    u, v, w, p, q, r, phi, theta = x
    de, da, dt = controls
    va = math.sqrt(u * u + v * v + w * w)
    alpha, beta = math.atan2(w, u), math.asin(v / va)
    qs = 0.5 * rho * va * va * S_M2
    cl = lift_coefficient(alpha) + CLQ * C_M * q / (2 * va) + CLDE * de
    cd = drag_coefficient(alpha, beta, de)
    ca, sa = math.cos(alpha), math.sin(alpha)
    bp, br = B_M * p / (2 * va), B_M * r / (2 * va)
    # lift and drag act in the stability frame, the side force along body y (eq. 4.18)
    fx = qs * (-cd * ca + cl * sa) + thrust(dt, va, rho) - MASS_KG * G * math.sin(theta)
    fz = qs * (-cd * sa - cl * ca) + MASS_KG * G * math.cos(theta) * math.cos(phi)
    fy = qs * (
        CY["beta"] * beta + CY["p"] * bp + CY["r"] * br + CY["da"] * da
    ) + MASS_KG * G * math.cos(theta) * math.sin(phi)
    roll = (
        qs
        * B_M
        * (CL_ROLL["beta"] * beta + CL_ROLL["p"] * bp + CL_ROLL["r"] * br + CL_ROLL["da"] * da)
    )
    pitch = qs * C_M * (CM0 + CMA * alpha + CMQ * C_M * q / (2 * va) + CMDE * de)
    yaw = qs * B_M * (CN["beta"] * beta + CN["p"] * bp + CN["r"] * br + CN["da"] * da)
    return BODY.accelerations(x, fx, fy, fz, roll, pitch, yaw)


def trim(
    airspeed_mps: float,
    roll_rad: float = 0.0,
    altitude_m: float = 0.0,
    throttle: float | None = None,
) -> Trim:
    """Level flight at airspeed_mps (a steady turn at roll_rad, its sideslip free: no
    rudder); with `throttle` given, the flight path is free instead of level (a climb)."""
    rho = density(altitude_m)
    phi = roll_rad

    def state(z: np.ndarray) -> tuple[np.ndarray, tuple[float, float, float]]:
        alpha, beta, theta, de, da, dt, turn = z
        return steady_state(airspeed_mps, alpha, beta, theta, phi, turn), (de, da, dt)

    def equations(z: np.ndarray) -> np.ndarray:
        x, controls = state(z)
        acc = derivatives(x, controls, rho)
        last = vertical_speed(x) if throttle is None else z[5] - throttle
        return np.array([*acc, last])

    z0 = np.array([0.05, 0.0, 0.05, 0.0, 0.0, 0.2, 0.0])
    if throttle is not None:
        z0[2] = 0.5
    root = solve_trim(equations, z0, "the X8 reference", airspeed_mps)
    x, (de, da, dt) = state(root)
    return Trim(
        airspeed_mps,
        float(root[0]),
        float(root[1]),
        float(x[7]),
        phi,
        de,
        da,
        dt,
        float(root[6]),
        thrust(dt, airspeed_mps, rho),
    )


def climb_rate(airspeed_mps: float, altitude_m: float = 0.0, throttle: float = 1.0) -> float:
    """Steady climb rate at airspeed_mps and the throttle, m/s."""
    t = trim(airspeed_mps, altitude_m=altitude_m, throttle=throttle)
    return airspeed_mps * math.sin(t.pitch_rad - t.alpha_rad)


def max_level_speed(altitude_m: float = 0.0) -> float:
    """The airspeed at which the level trim needs the full throttle, m/s."""
    return rigid_body.max_level_speed(
        lambda v: trim(v, altitude_m=altitude_m).throttle_norm, 25.0, 39.0
    )


def trimmed_lift_coefficient_max() -> tuple[float, float]:
    """(C_L, alpha) at the peak of the lift with the elevator that zeroes the pitching moment
    (q = 0): the lift the aircraft can hold in a 1 g trim."""
    alphas = np.linspace(0.1, 0.3, 20001)

    def cl_trimmed(alpha: float) -> float:
        de = -(CM0 + CMA * alpha) / CMDE
        return lift_coefficient(alpha) + CLDE * de

    cl = np.array([cl_trimmed(float(a)) for a in alphas])
    i = int(np.argmax(cl))
    return float(cl[i]), float(alphas[i])


def stall_speed(cl_max: float, rho: float = RHO_SL) -> float:
    """1 g stall speed, m/s, for a maximum lift coefficient."""
    return BODY.stall_speed(S_M2, cl_max, rho)
