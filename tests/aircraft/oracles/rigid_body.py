"""What the numpy reference models (`book`, `x8_reference`) share: Beard & McLain's (2012)
rigid-body equations (eqs. 3.14-3.17, the Gamma constants of eq. 3.13), the stall blend
(eqs. 4.9-4.10), the standard atmosphere, and the trim they both solve."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import scipy.optimize  # type: ignore[import-untyped]

G = 9.80665
RHO_SL = 1.225


def density(altitude_m: float) -> float:
    """ISA troposphere density, kg/m^3 (JSBSim's standard atmosphere to ~1e-4)."""
    return float(RHO_SL * (1.0 - 2.25577e-5 * altitude_m) ** 4.2559)


def stall_blend(alpha: float, m_blend: float, alpha0: float) -> float:
    """sigma(alpha), eq. 4.10."""
    a = math.exp(-m_blend * (alpha - alpha0))
    b = math.exp(m_blend * (alpha + alpha0))
    return (1.0 + a + b) / ((1.0 + a) * (1.0 + b))


def blended_lift(alpha: float, cl0: float, cla: float, m_blend: float, alpha0: float) -> float:
    """C_L(alpha), eq. 4.9: linear below the stall, a flat plate past it."""
    s = stall_blend(alpha, m_blend, alpha0)
    flat = 2.0 * math.copysign(1.0, alpha) * math.sin(alpha) ** 2 * math.cos(alpha)
    return (1.0 - s) * (cl0 + cla * alpha) + s * flat


class RigidBody:
    """Mass (kg) and inertia (kg m^2; jxz the book's integral of x z dm)."""

    def __init__(self, mass_kg: float, jx: float, jy: float, jz: float, jxz: float) -> None:
        self.mass_kg, self.jy = mass_kg, jy
        gamma = jx * jz - jxz * jxz  # eq. 3.13
        self.g1 = jxz * (jx - jy + jz) / gamma
        self.g2 = (jz * (jz - jy) + jxz * jxz) / gamma
        self.g3, self.g4 = jz / gamma, jxz / gamma
        self.g5, self.g6 = (jz - jx) / jy, jxz / jy
        self.g7 = ((jx - jy) * jx + jxz * jxz) / gamma
        self.g8 = jx / gamma

    def accelerations(
        self, x: np.ndarray, fx: float, fy: float, fz: float, roll: float, pitch: float, yaw: float
    ) -> np.ndarray:
        """(u', v', w', p', q', r') at x = (u, v, w, p, q, r, ...) under body forces (N) and
        moments (N m), eqs. 3.14-3.17."""
        u, v, w, p, q, r = x[:6]
        m = self.mass_kg
        return np.array(
            [
                r * v - q * w + fx / m,
                p * w - r * u + fy / m,
                q * u - p * v + fz / m,
                self.g1 * p * q - self.g2 * q * r + self.g3 * roll + self.g4 * yaw,
                self.g5 * p * r - self.g6 * (p * p - r * r) + pitch / self.jy,
                self.g7 * p * q - self.g1 * q * r + self.g4 * roll + self.g8 * yaw,
            ]
        )

    def stall_speed(self, wing_area_m2: float, cl_max: float, rho: float = RHO_SL) -> float:
        """1 g stall speed, m/s, for a maximum lift coefficient."""
        return math.sqrt(2.0 * self.mass_kg * G / (rho * wing_area_m2 * cl_max))


# ---- the trim both models solve: the same unknowns' state, climb and root -------------------


def steady_state(
    airspeed_mps: float, alpha: float, beta: float, theta: float, phi: float, turn_rps: float
) -> np.ndarray:
    """x = (u, v, w, p, q, r, phi, theta) of a steady flight: the body velocity at this
    airspeed, angle of attack and sideslip, and the body rates of a turn at turn_rps about the
    vertical (eq. 3.2's Euler-angle rates, phi' = theta' = 0)."""
    cb = math.cos(beta)
    u, w = airspeed_mps * math.cos(alpha) * cb, airspeed_mps * math.sin(alpha) * cb
    v = airspeed_mps * math.sin(beta)
    pqr = turn_rps * np.array(
        [-math.sin(theta), math.sin(phi) * math.cos(theta), math.cos(phi) * math.cos(theta)]
    )
    return np.array([u, v, w, *pqr, phi, theta])


def vertical_speed(x: np.ndarray) -> float:
    """h' (m/s, up) of a state x = (u, v, w, p, q, r, phi, theta) (eq. 3.1's down row)."""
    phi, theta = x[6], x[7]
    return float(
        x[0] * math.sin(theta)
        - x[1] * math.sin(phi) * math.cos(theta)
        - x[2] * math.cos(phi) * math.cos(theta)
    )


def solve_trim(
    equations: Callable[[np.ndarray], np.ndarray], z0: np.ndarray, what: str, airspeed_mps: float
) -> np.ndarray:
    """The root of a trim's equations from z0 (RuntimeError naming `what` when it has none)."""
    sol = scipy.optimize.root(equations, z0, method="hybr", options={"xtol": 1e-12})
    if not sol.success or np.abs(equations(sol.x)).max() > 1e-8:
        raise RuntimeError(f"{what} has no trim at {airspeed_mps} m/s: {sol.message}")
    root: np.ndarray = sol.x
    return root


def max_level_speed(level_throttle: Callable[[float], float], lo: float, hi: float) -> float:
    """The airspeed in [lo, hi] at which the level trim needs the full throttle, m/s."""
    return float(scipy.optimize.brentq(lambda v: level_throttle(v) - 1.0, lo, hi, xtol=1e-6))
