"""Added mass of the body (Eqs. 9-14, docs/model.md §2 and D4) and of the fins (Eq. 27, D13).

Evaluated once per configuration, in SI units; the results enter the flat parameter array.
"""
from __future__ import annotations

import math


def lamb_spheroid(length: float, diameter: float) -> tuple[float, float, float]:
    """Lamb's coefficients (k1, k2, k') of a prolate spheroid of given length and diameter.

    k1: surge, k2: sway, k': rotation about a transverse axis, each a fraction of the
    displaced mass (or its moment of inertia). Lamb, *Hydrodynamics*, 6th ed., §373; a sphere
    (length = diameter) gives k1 = k2 = 1/2, k' = 0.
    """
    if length < diameter:
        raise ValueError("prolate spheroid needs length >= diameter")
    e2 = 1.0 - (diameter / length) ** 2
    if e2 < 1e-8:
        return 0.5, 0.5, 0.0
    e = math.sqrt(e2)
    log = math.log((1 + e) / (1 - e))
    alpha0 = 2 * (1 - e2) / e ** 3 * (0.5 * log - e)
    beta0 = 1 / e2 - (1 - e2) / (2 * e ** 3) * log
    k1 = alpha0 / (2 - alpha0)
    k2 = beta0 / (2 - beta0)
    kp = e2 ** 2 * (beta0 - alpha0) / ((2 - e2) * (2 * e2 - (2 - e2) * (beta0 - alpha0)))
    return k1, k2, kp


def body_added_mass(cfg) -> dict:
    """m_ax, m_ay, I_az and the sway-yaw coupling Y_rdot of the body [kg, kg, kg m^2, kg m].

    Surge: Lamb's k1 times the displaced mass (D4) or Eq. (11) as printed, 2 pi rho l_e d_e^2/6.
    Sway and yaw: a spheroid of the same length and volume (Lamb's k2, k'), or slender-body
    strips of a cylinder of radius R between x2 and x1, Eqs. (9)-(10), whose first moment
    gives the coupling Y_rdot = -pi rho R^2 (x1^2 - x2^2)/2 (docs/model.md §2).
    """
    rho, am = cfg.fluid.density, cfg.added_mass
    le, de = am.ellipsoid_length, am.ellipsoid_diameter
    a, b = 0.5 * max(le, de), 0.5 * min(le, de)
    k1, k2, kp = lamb_spheroid(2 * a, 2 * b)
    displaced = rho * 4.0 / 3.0 * math.pi * a * b * b
    if am.surge_method == "lamb":
        m_ax = k1 * displaced
    else:
        m_ax = 2 * math.pi * rho * le * de ** 2 / 6          # Eq. (11) as printed
    coupling = 0.0
    if am.lateral_method == "ellipsoid":
        m_ay = k2 * displaced
        I_az = kp * displaced * (a * a + b * b) / 5
    else:
        R, x1, x2 = am.strip_radius, am.strip_front, am.strip_rear
        m_ay = math.pi * rho * R ** 2 * (x1 - x2)                  # Eq. (9)
        I_az = math.pi * rho * R ** 2 * (x1 ** 3 - x2 ** 3) / 3    # Eq. (10)
        if am.sway_yaw_coupling:
            coupling = -math.pi * rho * R ** 2 * (x1 ** 2 - x2 ** 2) / 2   # docs/model.md §2
    m_ax = m_ax if am.surge is None else am.surge
    m_ay = m_ay if am.sway is None else am.sway
    I_az = I_az if am.yaw is None else am.yaw
    return dict(m_ax=m_ax, m_ay=m_ay, I_az=I_az, Y_rdot=coupling)


def fin_added_mass_per_segment(rho: float, chord: float, l: float, model: str) -> float:
    """Added mass of one segment of length l [kg].

    'strip' (docs/model.md D13): a plate of chord c moving normal to itself carries 1/4 rho pi c^2
    per unit span, so l times that per segment. 'eq27': the paper's 1/4 rho pi l^2 c (Eq. 27),
    whose fin total shrinks as 1/n.
    """
    if model == "strip":
        return 0.25 * rho * math.pi * chord ** 2 * l
    return 0.25 * rho * math.pi * l ** 2 * chord           # Eq. (27)
