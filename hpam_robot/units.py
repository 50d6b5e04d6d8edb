"""The one place where the muscle tables' units meet MuJoCo's.

Force tables (``hpam_core``) work in mm, N and kPa; MuJoCo works in SI (m, kg, s, N). Every length
that crosses from a table or a :class:`~hpam_core.MuscleDesign` into a MuJoCo model goes through
:func:`mm_to_m`, and every length read back for a table lookup goes through :func:`m_to_mm` (or the
equivalent contraction :func:`contraction`). Forces are in N on both sides, so they are not
converted. Pressures stay in kPa: they never enter MuJoCo (the actuator layer turns them into
forces through the table), and ``kpa_to_pa`` is only used to build SI quantities such as a wall
pressure times a contact area.
"""

from __future__ import annotations

import numpy as np

M_PER_MM = 1e-3
"""Metres per millimetre."""
PA_PER_KPA = 1e3
"""Pascals per kilopascal."""


def mm_to_m(x_mm):
    """Length(s) in mm -> m (float for a scalar, ndarray otherwise)."""
    if np.ndim(x_mm) == 0:
        return float(x_mm) * M_PER_MM
    return np.asarray(x_mm, dtype=float) * M_PER_MM


def m_to_mm(x_m):
    """Length(s) in m -> mm (float for a scalar, ndarray otherwise)."""
    if np.ndim(x_m) == 0:
        return float(x_m) / M_PER_MM
    return np.asarray(x_m, dtype=float) / M_PER_MM


def mm2_to_m2(a_mm2):
    """Area(s) in mm^2 -> m^2."""
    if np.ndim(a_mm2) == 0:
        return float(a_mm2) * M_PER_MM**2
    return np.asarray(a_mm2, dtype=float) * M_PER_MM**2


def kpa_to_pa(p_kpa):
    """Pressure(s) in kPa -> Pa (N/m^2)."""
    if np.ndim(p_kpa) == 0:
        return float(p_kpa) * PA_PER_KPA
    return np.asarray(p_kpa, dtype=float) * PA_PER_KPA


def contraction(length_m, h_max_mm: float):
    """Contraction eps = 1 - L / h_max of a muscle of tendon length ``length_m`` (m) and relaxed
    height ``h_max_mm`` (mm). Dimensionless; negative when stretched past h_max."""
    return 1.0 - np.asarray(length_m, dtype=float) / mm_to_m(h_max_mm)


def muscle_length_m(eps, h_max_mm: float):
    """Tendon length (m) of a muscle of relaxed height ``h_max_mm`` (mm) at contraction ``eps``."""
    return (1.0 - np.asarray(eps, dtype=float)) * mm_to_m(h_max_mm)
