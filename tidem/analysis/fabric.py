"""Contact-force fabric in the x-z plane (the shear plane's normal section, Fig. 15).

Each contact normal n counts in the x-z plane with the weight n_x^2 + n_z^2 (its
projection's squared length: a normal along y counts for nothing), at the angle
theta = atan2(n_z, n_x) folded into [0, 180) deg (a contact has no sign).

- Fabric tensor F = sum w m m^T / sum w (m: the unit projection; trace 1), and the
  normal-force-weighted tensor G = sum w f_n m m^T / sum w f_n.
- For a distribution E(theta) = (1 + a cos 2(theta - theta_a)) / pi the eigenvalues
  of F are 1/2 +- a/4, so the contact-normal anisotropy is a = 2 (l1 - l2), its
  principal direction theta_a the major eigenvector's angle; G gives the same for the
  normal force (its anisotropy is the combined a + a_n of Rothenburg and Bathurst).
"""
from __future__ import annotations

import numpy as np
import pandas as pd


def _projected(normal: np.ndarray):
    weight = normal[:, 0] ** 2 + normal[:, 2] ** 2
    angle = np.arctan2(normal[:, 2], normal[:, 0]) % np.pi
    return weight, angle


def anisotropy(normal: np.ndarray, weight: np.ndarray | None = None) -> tuple[float, float]:
    """(a, theta_deg) of the x-z tensor sum w_i |n_i,xz|^2 m m^T (normalised); weight: extra
    per-contact weights (normal forces), None for the plain fabric."""
    w, angle = _projected(normal)
    if weight is not None:
        w = w * weight
    if not len(w) or w.sum() <= 0:
        return float("nan"), float("nan")
    c, s = np.cos(angle), np.sin(angle)
    tensor = np.array([[np.sum(w * c * c), np.sum(w * c * s)], [np.sum(w * c * s), np.sum(w * s * s)]]) / w.sum()
    values, vectors = np.linalg.eigh(tensor)
    major = vectors[:, 1]
    return float(2 * (values[1] - values[0])), float(np.degrees(np.arctan2(major[1], major[0])) % 180.0)


def fabric_summary(normal: np.ndarray, normal_force: np.ndarray) -> dict:
    """contacts, contact-normal anisotropy a_c and direction theta_c_deg, normal-force
    anisotropy a_f and direction theta_f_deg (degrees from +x towards +z)."""
    a_c, theta_c = anisotropy(normal)
    a_f, theta_f = anisotropy(normal, np.maximum(normal_force, 0.0))
    return {"contacts": int(len(normal)), "a_c": a_c, "theta_c_deg": theta_c, "a_f": a_f, "theta_f_deg": theta_f}


def rose(normal: np.ndarray, normal_force: np.ndarray, bins: int = 18) -> pd.DataFrame:
    """Rose diagram data: per direction bin (centre angle_deg in [0, 180)), the share of
    contacts (weighted as above) and their weighted mean normal force (N)."""
    w, angle = _projected(normal)
    index = np.minimum((angle / np.pi * bins).astype(int), bins - 1)
    share = np.bincount(index, weights=w, minlength=bins)
    force = np.bincount(index, weights=w * normal_force, minlength=bins)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean_force = np.where(share > 0, force / np.where(share > 0, share, 1.0), 0.0)
    total = share.sum()
    return pd.DataFrame({"angle_deg": (np.arange(bins) + 0.5) * 180.0 / bins,
                         "contact_share": share / total if total > 0 else share,
                         "mean_normal_force": mean_force})
