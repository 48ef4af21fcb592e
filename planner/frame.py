"""The frozen local-level frame (E16): origin at the ownship, x along its heading, z down."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


class LocalFrame:
    """p_local = R(psi) (p_ned - p_o), p_ned = R(psi)^T p_local + p_o, v_local = R(psi) v_ned."""

    __slots__ = ("origin_ned", "heading_rad", "cos_psi", "sin_psi", "rotation", "_rotation_t")

    def __init__(self, origin_ned: ArrayLike, heading_rad: float) -> None:
        self.origin_ned: FloatArray = np.array(origin_ned, dtype=np.float64).reshape(3)
        self.heading_rad = float(heading_rad)
        self.cos_psi = math.cos(self.heading_rad)
        self.sin_psi = math.sin(self.heading_rad)
        c, s = self.cos_psi, self.sin_psi
        # E16: R(psi)
        self.rotation: FloatArray = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
        self._rotation_t: FloatArray = self.rotation.T

    def to_local(self, points_ned: ArrayLike) -> FloatArray:
        """NED points (..., 3) into the local frame."""
        return (np.asarray(points_ned, dtype=np.float64) - self.origin_ned) @ self._rotation_t

    def to_ned(self, points_local: ArrayLike) -> FloatArray:
        """Local points (..., 3) back to NED."""
        return np.asarray(points_local, dtype=np.float64) @ self.rotation + self.origin_ned

    def vectors_to_local(self, vectors_ned: ArrayLike) -> FloatArray:
        """NED vectors (velocities, ...) (..., 3) into the local frame (no translation)."""
        return np.asarray(vectors_ned, dtype=np.float64) @ self._rotation_t
