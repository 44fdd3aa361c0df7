"""The Mohr-Coulomb envelope of a set of direct shear tests."""
import math

import numpy as np


def mohr_coulomb(sigma: np.ndarray, tau: np.ndarray) -> dict:
    """Least-squares tau = c + sigma tan(phi) through (normal stress, shear stress) points (Pa):
    cohesion (Pa), friction_deg, r2, rms residual (Pa), points."""
    sigma, tau = np.asarray(sigma, float), np.asarray(tau, float)
    slope, intercept = np.polyfit(sigma, tau, 1)
    fit = intercept + slope * sigma
    ss_res = float(np.sum((tau - fit) ** 2))
    ss_tot = float(np.sum((tau - tau.mean()) ** 2))
    return {"cohesion": float(intercept), "friction_deg": float(math.degrees(math.atan(slope))),
            "r2": 1.0 - ss_res / ss_tot if ss_tot > 0 else 1.0, "rms_residual": math.sqrt(ss_res / len(tau)),
            "points": len(tau)}
