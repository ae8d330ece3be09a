"""Per-foot figures of a distribution: required / available for adhesion, friction and the centre of pressure.

Against the exact sets (the round friction cone, the round or rectangular pad), not the inscribed polygons
of `contact.contact_rows`: a utilisation ≤ 1 is admissible, and the polygons' rows can bind below 1.
"""

from __future__ import annotations

import numpy as np

from tripod_opt.analysis.grip.contact import F_N, F_T
from tripod_opt.config.hardware_sections import GripConfig


def _ratio(required: np.ndarray, available: np.ndarray) -> np.ndarray:
    """required / available; 0 where nothing is required, inf where something is but none is available."""
    required = np.asarray(required, dtype=float)
    available = np.broadcast_to(np.asarray(available, dtype=float), required.shape)
    out = np.full(required.shape, np.nan)
    need = np.isfinite(required)
    out[need & (required <= 0)] = 0.0
    pos = need & (required > 0)
    out[pos & (available > 0)] = required[pos & (available > 0)] / available[pos & (available > 0)]
    out[pos & ~(available > 0)] = np.inf
    return out


def pad_load_N(wrench: np.ndarray, adhesion_N: float) -> np.ndarray:
    """N = f_n + F_adh: the pad's normal load (…,)."""
    return np.asarray(wrench)[..., F_N] + adhesion_N


def friction_utilisation(wrench: np.ndarray, cfg: GripConfig, adhesion_N: float) -> np.ndarray:
    """|f_t| / (μ N) against the exact (round) cone; ≤ 1 admissible."""
    wrench = np.asarray(wrench)
    return _ratio(np.linalg.norm(wrench[..., F_T], axis=-1), cfg.friction_mu * pad_load_N(wrench, adhesion_N))


def centre_of_pressure_m(wrench: np.ndarray, adhesion_N: float) -> np.ndarray:
    """(…, 2) CoP offset r from the pad centre: m = r × (N ẑ) gives r = (−m_y, m_x) / N."""
    wrench = np.asarray(wrench)
    load = pad_load_N(wrench, adhesion_N)[..., None]
    moment = np.stack([-wrench[..., 4], wrench[..., 3]], axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = moment / load
    return np.where((moment == 0) & (load >= 0), 0.0, np.where(load > 0, r, np.nan))


def cop_margin_m(wrench: np.ndarray, cfg: GripConfig, adhesion_N: float) -> np.ndarray:
    """Distance of the CoP inside the pad's edge [m] (exact shape; negative outside; 0 for point feet)."""
    r = centre_of_pressure_m(wrench, adhesion_N)
    if cfg.pad_shape == "circle":
        return cfg.radius_m - np.linalg.norm(r, axis=-1)
    half_x, half_y = cfg.half_sizes_m
    return np.minimum(half_x - np.abs(r[..., 0]), half_y - np.abs(r[..., 1]))


def cop_utilisation(wrench: np.ndarray, cfg: GripConfig, adhesion_N: float) -> np.ndarray:
    """|r| / R (circle) or max(|r_x| / X, |r_y| / Y) (rectangle); ≤ 1 inside the pad."""
    r = np.abs(centre_of_pressure_m(wrench, adhesion_N))
    if cfg.pad_shape == "circle":
        return _ratio(np.linalg.norm(r, axis=-1), np.asarray(cfg.radius_m))
    half_x, half_y = cfg.half_sizes_m
    return np.fmax(_ratio(r[..., 0], np.asarray(half_x)), _ratio(r[..., 1], np.asarray(half_y)))


def adhesion_utilisation(pull_N: np.ndarray, cfg: GripConfig) -> np.ndarray:
    """pull / F_adh (configured); 0 where the foot pushes."""
    return _ratio(pull_N, np.asarray(cfg.adhesion_N))
