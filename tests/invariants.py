"""Invariants the conservation tests share."""
import numpy as np

from pecfin.physics import layout as L
from pecfin.physics.reference import mass_matrix_and_energy


def stored_energy(res, i):
    """Kinetic energy (added masses included) plus the joint springs' potential energy
    T + V [J] of the run ``res`` at its sample ``i`` (docs/model.md §5.5)."""
    s, sv = res.state[i], res.servo[i]
    p, lay = res.model.p, res.model.layout
    V = 0.0
    for f, a in enumerate(L.part_offsets(p)):
        th, KS = s[lay.angles(f)], L.part_array(p, a, "K_S")
        V += 0.5 * np.sum(KS * (th - np.concatenate([[sv[2 * f]], th[:-1]])) ** 2)
    return mass_matrix_and_energy(s, p)[1] + V
