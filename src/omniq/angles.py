"""Plane angles: one wrapping convention for the whole package."""

from __future__ import annotations

import numpy as np


def wrap_angle(angle: float) -> float:
    """`angle` wrapped to [-pi, pi)."""
    return float((angle + np.pi) % (2.0 * np.pi) - np.pi)


def yaw_of_quaternion(quat: np.ndarray) -> float:
    """Heading (rotation about world z) of a (w, x, y, z) quaternion."""
    w, x, y, z = quat
    return float(np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))
