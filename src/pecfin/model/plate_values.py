"""The layout values of a fin flexible in two directions (``fins.kind = "two_direction"``,
docs/model.md §12.8) from its chain's: m rays with their strips' shares of the structure, the
sectional added mass and the spanwise joints, and the constant matrices that couple the rays
(:mod:`pecfin.physics.plate`, Eqs. P1-P8)."""
from __future__ import annotations

import functools
from typing import Any

import numpy as np

from pecfin.model.config import Config
from pecfin.model.part_values import joint_constants
from pecfin.physics import plate as P
from pecfin.physics.chain import segment_inertia
from pecfin.physics.layout import PART_RAYS


def plate_rigidities(cfg: Config) -> P.Rigidities:
    """The sheet's rigidities [N m] (Eq. P2): B1 = EI/c from fins.bending_stiffness (the
    spanwise rigidity stated as EI, so the straight chord is the chain), D2 and D66 from the
    modulus and shear ratios (the thickness cancels: D2 = B1 (E2/E1)/(1 - nu12^2 E2/E1),
    D66 = B1 G12/E1, G12 by Huber's sqrt(E1 E2)/(2 (1 + sqrt(nu12 nu21))) unless given, the
    isotropic E/(2 (1 + nu)) at E2 = E1) unless [plate] gives them directly; D12 = nu12 D2
    (docs/model.md §12.8)."""
    pl, fin = cfg.plate, cfg.fins
    B1 = fin.bending_stiffness / fin.chord
    ratio = pl.modulus_ratio
    D2 = (B1 * ratio / (1.0 - pl.poisson ** 2 * ratio) if pl.chordwise_rigidity is None
          else pl.chordwise_rigidity)
    root = np.sqrt(ratio)                       # Huber: G12/E1 = sqrt(r)/(2 (1 + nu12 sqrt(r)))
    shear = root / (2.0 * (1.0 + pl.poisson * root)) if pl.shear_ratio is None else pl.shear_ratio
    D66 = B1 * shear if pl.twist_rigidity is None else pl.twist_rigidity
    return P.Rigidities(B1, D2, pl.poisson, D66)


def sectional_added_mass(cfg: Config) -> np.ndarray:
    """The m x m sectional added mass [kg/m] across the chord (Eq. P8), read-only: computed
    once per (m, chord, density), not once per fin and model (a few ms each)."""
    return _added_mass(cfg.plate.rays, cfg.fins.chord, cfg.fluid.density)


@functools.lru_cache(maxsize=64)
def _added_mass(m: int, chord: float, rho: float) -> np.ndarray:
    A = P.added_mass(m, chord, rho)
    A.flags.writeable = False
    return A


def plate_values(cfg: Config, chain: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """A pectoral fin's layout values as m rays, from its chain's ``chain`` (n segments of
    length l and structural mass m_s each), and the derived values.

    Ray j (height z_j, strip width b_j, Eq. P1) has the structural mass m_s b_j/c in today's
    segment inertia (D13) and EI b_j/c, damping b b_j/c in its joints (Eq. 24, D12). The water
    couples the rays' segments through the sectional added mass A (Eq. P8), the plate through
    its chordwise and twist stiffness (Eqs. P5-P6; docs/model.md §12.8). With
    ``plate.chord_rigid`` the rays share the chain's n angles.
    """
    fin, pl = cfg.fins, cfg.plate
    m, n, S, c = pl.rays, fin.segments, fin.span, fin.chord
    l, m_s = S / n, fin.mass / n
    z, b = P.rays(m, c)
    A = sectional_added_mass(cfg)
    inertia = np.array([segment_inertia(m_s * bj / c, 0.0, l, "coupled") for bj in b])
    KS, KD = zip(*(joint_constants(fin.bending_stiffness * bj / c, fin.damping * bj / c, S, n,
                                   fin.joint_rule, fin.root_stiffness_scale) for bj in b))
    R = plate_rigidities(cfg)
    bodies = n if pl.chord_rigid else m * n
    values = dict(chain, kind=PART_RAYS, n=bodies, m_seg=fin.mass / bodies, rays=float(m),
                  chord_rigid=1.0 if pl.chord_rigid else 0.0, ray_width=b,
                  ray_height=0.5 * c - z, ray_inertia=inertia.ravel(), plate_A=A,
                  K_S=np.concatenate(KS), K_D=np.concatenate(KD),
                  plate_D2=0.0 if pl.chord_rigid else R.D2, plate_nu12=R.nu12,
                  plate_D66=0.0 if pl.chord_rigid else R.D66)
    derived = {"plate B1 = EI/c [N m]": R.B1, "plate D1 [N m]": R.D1, "plate D2 [N m]": R.D2,
               "plate D12 [N m]": R.D12, "plate D66 [N m]": R.D66,
               "plate rays m [-]": m, "plate bodies per fin [-]": m * n,
               "sectional added mass, rigid heave [kg/m]": float(A.sum())}
    return values, derived
