"""Vectorised leg kinematics of the 3-DoF (HAA-HFE-KFE) legs.

All functions broadcast over leading batch dimensions; the last two axes are
(leg, coordinate) with legs ordered LF, RF, LH, RH. Positions are foot-sphere
centres in the base frame (x forward, y left, z up).

Leg model: HAA rotates about base x at ``haa``; the HFE joint sits at offset
``(dx, dy, 0)`` in the HAA-rotated frame; HFE and KFE rotate about y; thigh and
shank hang along -z at zero angles. Front knees point backwards (KFE < 0),
hind knees forwards (KFE > 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import RobotConfig

LEG_NAMES = ("LF", "RF", "LH", "RH")
SIGN_X = np.array([1.0, 1.0, -1.0, -1.0])
SIGN_Y = np.array([1.0, -1.0, 1.0, -1.0])
KNEE_SIGN = -SIGN_X  # front knees bend with negative KFE angle


@dataclass(frozen=True)
class LegGeometry:
    haa: np.ndarray  # (4, 3) HAA joint positions in the base frame
    dx: np.ndarray  # (4,) HFE offset along x
    dy: np.ndarray  # (4,) HFE offset along y (signed)
    l1: float
    l2: float

    @classmethod
    def from_config(cls, cfg: RobotConfig) -> LegGeometry:
        hx, hy, hz = cfg.body.haa_pos
        ox, oy, _ = cfg.body.hfe_offset
        haa = np.stack([SIGN_X * hx, SIGN_Y * hy, np.full(4, hz)], axis=-1)
        return cls(haa, SIGN_X * ox, SIGN_Y * oy, cfg.leg.thigh_length, cfg.leg.shank_length)


def forward(geo: LegGeometry, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Foot positions (..., 4, 3) and Jacobians d p / d q (..., 4, 3, 3)."""
    q0, q1, q2 = q[..., 0], q[..., 1], q[..., 2]
    q12 = q1 + q2
    s1, c1, s12, c12 = np.sin(q1), np.cos(q1), np.sin(q12), np.cos(q12)
    s0, c0 = np.sin(q0), np.cos(q0)
    x = geo.dx - geo.l1 * s1 - geo.l2 * s12
    z = -geo.l1 * c1 - geo.l2 * c12
    y = geo.dy
    p = np.empty(q.shape)
    p[..., 0] = geo.haa[:, 0] + x
    p[..., 1] = geo.haa[:, 1] + y * c0 - z * s0
    p[..., 2] = geo.haa[:, 2] + y * s0 + z * c0
    dx1 = -geo.l1 * c1 - geo.l2 * c12
    dz1 = geo.l1 * s1 + geo.l2 * s12
    dx2 = -geo.l2 * c12
    dz2 = geo.l2 * s12
    jac = np.zeros(q.shape + (3,))
    jac[..., 1, 0] = -y * s0 - z * c0
    jac[..., 2, 0] = y * c0 - z * s0
    jac[..., 0, 1] = dx1
    jac[..., 1, 1] = -dz1 * s0
    jac[..., 2, 1] = dz1 * c0
    jac[..., 0, 2] = dx2
    jac[..., 1, 2] = -dz2 * s0
    jac[..., 2, 2] = dz2 * c0
    return p, jac


def inverse(geo: LegGeometry, p: np.ndarray) -> np.ndarray:
    """Joint angles (..., 4, 3) placing the feet at base-frame positions ``p``.

    Unreachable targets are projected onto the workspace (leg length clipped).
    """
    r = p - geo.haa
    ry, rz = r[..., 1], r[..., 2]
    d2 = ry * ry + rz * rz
    zl = -np.sqrt(np.maximum(d2 - geo.dy**2, 1e-6))
    q0 = np.arctan2(rz, ry) - np.arctan2(zl, geo.dy)
    q0 = (q0 + np.pi) % (2.0 * np.pi) - np.pi
    xl = r[..., 0] - geo.dx
    lmin = abs(geo.l1 - geo.l2) + 0.05
    lmax = (geo.l1 + geo.l2) * 0.995
    length = np.clip(np.sqrt(xl * xl + zl * zl), lmin, lmax)
    c2 = np.clip((length**2 - geo.l1**2 - geo.l2**2) / (2.0 * geo.l1 * geo.l2), -1.0, 1.0)
    q2 = KNEE_SIGN * np.arccos(c2)
    q1 = np.arctan2(-xl, -zl) - np.arctan2(geo.l2 * np.sin(q2), geo.l1 + geo.l2 * np.cos(q2))
    return np.stack([q0, q1, q2], axis=-1)
