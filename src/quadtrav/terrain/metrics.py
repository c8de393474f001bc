"""Geometric measures of a height array, used to bound, describe and test terrain."""

from __future__ import annotations

import numpy as np


def max_slope_deg(heights: np.ndarray, resolution: float) -> float:
    """Steepest ground slope, degrees, from central differences."""
    gy, gx = np.gradient(np.asarray(heights, np.float64), resolution)
    return float(np.degrees(np.arctan(np.hypot(gx, gy).max())))


def max_step_m(heights: np.ndarray) -> float:
    """Largest height jump between two neighbouring samples (4-neighbourhood), metres."""
    h = np.asarray(heights, np.float64)
    return float(max(np.abs(np.diff(h, axis=0)).max(), np.abs(np.diff(h, axis=1)).max()))


def describe(heights: np.ndarray, resolution: float) -> dict[str, float]:
    """A small, JSON-ready summary of a height array."""
    h = np.asarray(heights, np.float64)
    return {
        "min_m": round(float(h.min()), 4),
        "max_m": round(float(h.max()), 4),
        "max_slope_deg": round(max_slope_deg(h, resolution), 2),
        "max_step_m": round(max_step_m(h), 4),
    }
