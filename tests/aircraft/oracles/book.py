"""Beard & McLain's Aerosonde rebuilt from the book's equations, the reference for the JSBSim model.

Small Unmanned Aircraft (2012): the equations of motion (eqs. 3.14-3.17), the forces and
moments (eqs. 4.18-4.20 with the stall blend, eqs. 4.9-4.10, and the drag polar, eq. 4.11),
App. E's Aerosonde coefficients and the motor and propeller of the book's supplement (ch. 4
update: KV, resistance, no-load current). Pure numpy, no JSBSim: docs/fidelity.py and
tests/aircraft/test_book_figures.py fly the JSBSim model and compare it with this.

`Book(...)` holds the choices: the book's own values by default; `Book.wellclear()` the three
that aircraft/aerosonde/aerosonde.xml changes (C_D_p 0.043 for the table's 0, C_n_p -0.069,
elevator drag C_D_de |de|), so that the physics compared is the same.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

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

MASS_KG = 11.0
JX, JY, JZ, JXZ = 0.8244, 1.135, 1.759, 0.1204  # kg m^2, the book's Jxz = integral of x z dm
S_M2, B_M, C_M = 0.55, 2.8956, 0.18994
AR = B_M * B_M / S_M2
E_OSWALD = 0.9
CL0, CLA, CLQ, CLDE = 0.23, 5.61, 7.95, 0.13
CM0, CMA, CMQ, CMDE = 0.0135, -2.74, -38.21, -0.99
CDDE = 0.0135
M_BLEND, ALPHA0 = 50.0, 0.47
CY = {"beta": -0.98, "p": 0.0, "r": 0.0, "da": 0.075, "dr": 0.19}
CL_ROLL = {"beta": -0.13, "p": -0.51, "r": 0.25, "da": 0.17, "dr": 0.0024}
CN = {"beta": 0.073, "r": -0.095, "da": -0.011, "dr": -0.069}
# motor and propeller (supplement): V_max, KV 145 rpm/V, R, i0; 20 in; C_T(J), C_Q(J)
V_MAX, KV_RPM_PER_V, R_MOTOR, I0 = 44.4, 145.0, 0.042, 1.5
K_V = 60.0 / (2.0 * math.pi * KV_RPM_PER_V)
K_Q = K_V
D_PROP = 20.0 * 0.0254
C_T = (0.09357, -0.06044, -0.1079)
C_Q = (0.005230, 0.004970, -0.01664)

BODY = RigidBody(MASS_KG, JX, JY, JZ, JXZ)


def stall_blend(alpha: float) -> float:
    """sigma(alpha), eq. 4.10."""
    return rigid_body.stall_blend(alpha, M_BLEND, ALPHA0)


def lift_coefficient(alpha: float) -> float:
    """C_L(alpha), eq. 4.9: linear below the stall, a flat plate past it."""
    return rigid_body.blended_lift(alpha, CL0, CLA, M_BLEND, ALPHA0)


def propeller(throttle: float, va: float, rho: float) -> tuple[float, float, float]:
    """(thrust N, torque N m, speed rad/s): the motor torque equals the propeller's."""
    v_in = V_MAX * throttle
    a = rho * D_PROP**5 * C_Q[0] / (2.0 * math.pi) ** 2
    b = rho * D_PROP**4 * C_Q[1] * va / (2.0 * math.pi) + K_Q * K_V / R_MOTOR
    c = rho * D_PROP**3 * C_Q[2] * va * va - K_Q * v_in / R_MOTOR + K_Q * I0
    omega = max(0.0, (-b + math.sqrt(max(0.0, b * b - 4.0 * a * c))) / (2.0 * a))
    n2, nv = omega * omega / (4.0 * math.pi**2), va * omega / (2.0 * math.pi)
    thrust = rho * (D_PROP**4 * C_T[0] * n2 + D_PROP**3 * C_T[1] * nv + D_PROP**2 * C_T[2] * va**2)
    torque = rho * (D_PROP**5 * C_Q[0] * n2 + D_PROP**4 * C_Q[1] * nv + D_PROP**3 * C_Q[2] * va**2)
    return thrust, torque, omega


@dataclass(frozen=True)
class Trim:
    """A steady state of the book's model: angles in rad, turn rate in rad/s."""

    airspeed_mps: float
    alpha_rad: float
    pitch_rad: float
    roll_rad: float
    elevator_rad: float
    aileron_rad: float
    rudder_rad: float
    throttle_norm: float
    turn_rate_rps: float
    thrust_n: float


@dataclass(frozen=True)
class Book:
    """The book's model; the defaults are the book's own values."""

    cd_p: float = 0.0  # App. E's table
    cn_p: float = 0.069  # App. E's table
    elevator_drag_abs: bool = False  # the book's C_D_de de; wellclear: C_D_de |de|

    @classmethod
    def wellclear(cls) -> Book:
        """The book's model with aircraft/aerosonde/aerosonde.xml's three choices."""
        return cls(cd_p=0.043, cn_p=-0.069, elevator_drag_abs=True)

    def with_cd_p(self, cd_p: float) -> Book:
        return replace(self, cd_p=cd_p)

    def drag_coefficient(self, alpha: float, elevator: float) -> float:
        """Eq. 4.11 (the polar) plus the elevator's drag."""
        de = abs(elevator) if self.elevator_drag_abs else elevator
        return self.cd_p + (CL0 + CLA * alpha) ** 2 / (math.pi * E_OSWALD * AR) + CDDE * de

    def derivatives(
        self, x: np.ndarray, controls: tuple[float, float, float, float], rho: float
    ) -> np.ndarray:
        """(u', v', w', p', q', r') at x = (u, v, w, p, q, r, phi, theta), eqs. 3.14-3.17."""
        u, v, w, p, q, r, phi, theta = x
        de, da, dr, dt = controls
        va = math.sqrt(u * u + v * v + w * w)
        alpha, beta = math.atan2(w, u), math.asin(v / va)
        qs = 0.5 * rho * va * va * S_M2
        cl = lift_coefficient(alpha) + CLQ * C_M * q / (2 * va) + CLDE * de
        cd = self.drag_coefficient(alpha, de)
        ca, sa = math.cos(alpha), math.sin(alpha)
        thrust, torque, _ = propeller(dt, va, rho)
        bp, br = B_M * p / (2 * va), B_M * r / (2 * va)
        fx = qs * (-cd * ca + cl * sa) + thrust - MASS_KG * G * math.sin(theta)
        fz = qs * (-cd * sa - cl * ca) + MASS_KG * G * math.cos(theta) * math.cos(phi)
        fy = qs * (
            CY["beta"] * beta + CY["p"] * bp + CY["r"] * br + CY["da"] * da + CY["dr"] * dr
        ) + MASS_KG * G * math.cos(theta) * math.sin(phi)
        roll = (
            qs
            * B_M
            * (
                CL_ROLL["beta"] * beta
                + CL_ROLL["p"] * bp
                + CL_ROLL["r"] * br
                + CL_ROLL["da"] * da
                + CL_ROLL["dr"] * dr
            )
            - torque
        )
        pitch = qs * C_M * (CM0 + CMA * alpha + CMQ * C_M * q / (2 * va) + CMDE * de)
        yaw = (
            qs
            * B_M
            * (CN["beta"] * beta + self.cn_p * bp + CN["r"] * br + CN["da"] * da + CN["dr"] * dr)
        )
        return BODY.accelerations(x, fx, fy, fz, roll, pitch, yaw)

    def trim(
        self,
        airspeed_mps: float,
        roll_rad: float = 0.0,
        altitude_m: float = 0.0,
        throttle: float | None = None,
        sideslip_rad: float = 0.0,
    ) -> Trim:
        """Level flight (a turn at roll_rad, at sideslip_rad: 0 is coordinated) at
        airspeed_mps; with `throttle` given, the flight path is free instead of level (the
        climb: `climb_rate`)."""
        rho = density(altitude_m)
        phi = roll_rad

        def state(z: np.ndarray) -> tuple[np.ndarray, tuple[float, float, float, float]]:
            alpha, theta, de, da, dr, dt, turn = z
            x = steady_state(airspeed_mps, alpha, sideslip_rad, theta, phi, turn)
            return x, (de, da, dr, dt)

        def equations(z: np.ndarray) -> np.ndarray:
            x, controls = state(z)
            acc = self.derivatives(x, controls, rho)
            # level: h' = 0; a climb: the throttle given, the flight path free
            last = vertical_speed(x) if throttle is None else z[5] - throttle
            return np.array([*acc, last])

        z0 = np.array([0.06, 0.06, -0.15, 0.0, 0.0, 0.7, 0.0])
        if throttle is not None:
            z0[1] = 0.3
        root = solve_trim(equations, z0, "the book's model", airspeed_mps)
        x, (de, da, dr, dt) = state(root)
        return Trim(
            airspeed_mps,
            float(root[0]),
            float(x[7]),
            phi,
            de,
            da,
            dr,
            dt,
            float(root[6]),
            propeller(dt, airspeed_mps, rho)[0],
        )

    def climb_rate(self, airspeed_mps: float, altitude_m: float = 0.0) -> float:
        """Steady full-throttle climb rate at airspeed_mps, m/s (a trim with the throttle 1)."""
        t = self.trim(airspeed_mps, altitude_m=altitude_m, throttle=1.0)
        return airspeed_mps * math.sin(t.pitch_rad - t.alpha_rad)

    def max_level_speed(self, altitude_m: float = 0.0) -> float:
        """The airspeed at which the level trim needs the full throttle, m/s."""
        return rigid_body.max_level_speed(
            lambda v: self.trim(v, altitude_m=altitude_m).throttle_norm, 25.0, 60.0
        )

    def aileron_yaw_acceleration(
        self, airspeed_mps: float, aileron_step_rad: float, altitude_m: float = 0.0
    ) -> float:
        """r' (rad/s^2) just after an aileron step from the level trim (eq. 3.17)."""
        t = self.trim(airspeed_mps, altitude_m=altitude_m)
        x = np.array(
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
        controls = (t.elevator_rad, t.aileron_rad + aileron_step_rad, t.rudder_rad, t.throttle_norm)
        return float(self.derivatives(x, controls, density(altitude_m))[5])


def lift_coefficient_max() -> tuple[float, float]:
    """(C_L,max, alpha at it) of eq. 4.9 with the elevator at 0."""
    alphas = np.linspace(0.3, 0.5, 20001)
    cl = np.array([lift_coefficient(float(a)) for a in alphas])
    i = int(np.argmax(cl))
    return float(cl[i]), float(alphas[i])


def stall_speed(cl_max: float, rho: float = RHO_SL) -> float:
    """1 g stall speed, m/s, for a maximum lift coefficient."""
    return BODY.stall_speed(S_M2, cl_max, rho)
