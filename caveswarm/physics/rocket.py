"""Tsiolkovsky rocket equation both ways, and hover time. All functions broadcast over arrays.

Source: the ideal rocket equation dv = v_e ln(m0 / m1), v_e = Isp g0 (g0 = 9.80665 m/s^2).
Hover: thrust equals weight, so the propellant mass flow is m g / v_e and the mass decays as
m(t) = m0 exp(-g t / v_e); hence t = (v_e / g) ln(m0 / (m0 - mp)) (FACTS.md, "Propellants").
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from caveswarm.physics.body import G0_MPS2


def delta_v_mps(isp_s: ArrayLike, m0_kg: ArrayLike, propellant_kg: ArrayLike) -> np.ndarray:
    """Delta-v (m/s) from burning ``propellant_kg`` out of a vehicle of initial mass ``m0_kg``.

    dv = Isp g0 ln(m0 / (m0 - mp)). Raises nothing; mp >= m0 gives inf.
    """
    m0 = np.asarray(m0_kg, dtype=float)
    mp = np.asarray(propellant_kg, dtype=float)
    with np.errstate(divide="ignore"):
        return np.asarray(isp_s, dtype=float) * G0_MPS2 * np.log(m0 / (m0 - mp))


def propellant_for_delta_v_kg(isp_s: ArrayLike, m0_kg: ArrayLike, dv_mps: ArrayLike) -> np.ndarray:
    """Propellant (kg) needed for ``dv_mps`` starting at mass ``m0_kg``.

    mp = m0 (1 - exp(-dv / (Isp g0))); always < m0, so mass never reaches zero. Whether it
    stays above the dry mass is the caller's check against the fuel on board.
    """
    dv = np.asarray(dv_mps, dtype=float)
    return np.asarray(m0_kg, dtype=float) * -np.expm1(-dv / (np.asarray(isp_s, float) * G0_MPS2))


def hover_time_s(isp_s: ArrayLike, m0_kg: ArrayLike, propellant_kg: ArrayLike, g_mps2: ArrayLike):
    """Longest hover (s) on ``propellant_kg``: t = (Isp g0 / g) ln(m0 / (m0 - mp))."""
    return delta_v_mps(isp_s, m0_kg, propellant_kg) / np.asarray(g_mps2, dtype=float)


def propellant_for_hover_kg(
    isp_s: ArrayLike, m0_kg: ArrayLike, t_s: ArrayLike, g_mps2: ArrayLike
) -> np.ndarray:
    """Propellant (kg) to hover for ``t_s``: mp = m0 (1 - exp(-g t / (Isp g0)))."""
    dv = np.asarray(g_mps2, dtype=float) * np.asarray(t_s, dtype=float)
    return propellant_for_delta_v_kg(isp_s, m0_kg, dv)
