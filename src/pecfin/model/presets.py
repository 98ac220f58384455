"""Named parameter sets shipped with pecfin (``pecfin presets``)."""
from __future__ import annotations

from typing import Any

from pecfin.model.config import Config
from pecfin.errors import ConfigError

#: the consistent joint rule (K_1 = 2 EI/l, K_D,1 = 2 b/l, docs/model.md D12): every preset's
#: chains but the paper's fitted n = 3 pectoral fins of aim2013 and aim2013-printed
CONSISTENT = {"fins.joint_rule": "consistent"}

#: tro2016's joint, derived from the timing criteria of docs/model.md §10.7
#: (pecfin.studies.cases.joint_timing): K_phi = E w t^3/(12 L) = 1.0e6 * 0.045 * 0.35e-3^3 / (12 *
#: 5e-3) = 3.2e-5 N m/rad, below the 4.5e-5 at which the 0.5 Hz recovery no longer feathers
#: 60 deg by its middle; the 65 deg limit, 5 deg beyond the criterion, shortens the return
#: that the water, not the spring, drives
TRO2016_JOINT = {"fins.kind": "feathering", "actuation.recovery_ratio": 1.0,
                 "feathering.joint_modulus": 1.0e6, "feathering.joint_thickness": 0.35e-3,
                 "feathering.limit": 65.0}

#: name -> (description, dotted overrides of the defaults); ``pecfin presets`` lists them
PRESETS: dict[str, tuple[str, dict[str, Any]]] = {
    "aim2013": (
        "The paper's robot: every value it states (mass, size, fin geometry, n = 3, K_S, K_D, "
        "recovery at f/5); C_D, C_L, C_M and all unstated values estimated from stated physics "
        "(docs/model.md D10, §9). The joints keep the paper's equal K_S = EI/l, K_D = b/l "
        "(fins.joint_rule = 'equal'): the paper fitted its C_D, C_L, C_M with that n = 3 chain "
        "(Sec. III); a refinement (fins.segments changed) keeps it too, so set "
        "fins.joint_rule = 'consistent' with it for the second-order chain (docs/model.md D12).",
        {"fins.joint_rule": "equal"},
    ),
    "aim2013-printed": (
        "aim2013 with the paper's fitted C_D = 1.82e3, C_L = 10.5, C_M = 20.6e-3 kg m^2 as "
        "printed (docs/model.md D10); S_A, which the paper does not give, as in aim2013; the "
        "paper's equal K_S at every joint (the default fins.joint_rule), with which these "
        "were fitted (D12).",
        {"coefficients.drag": 1.82e3, "coefficients.lift": 10.5,
         "coefficients.yaw_damping": 20.6e-3},
    ),
    "rigid-plate": (
        "The rigid-joint fin of the passive-joint comparison (docs/model.md §10): the aim2013 "
        "fin's span, chord and mass as one rigid plate, its feathering joint locked, rowed "
        "with the AIM 2013 stroke (recovery at f/5).",
        {**CONSISTENT, "fins.kind": "feathering", "feathering.locked": True},
    ),
    "tro2016": (
        "A passive feathering joint in the manner of Behbahani & Tan (IEEE T-RO 2016) with "
        "symmetric strokes (recovery ratio 1): the rigid plate of 'rigid-plate' on a 5 mm long, "
        "0.35 mm thick strip of a soft printed elastomer (E = 1.0 MPa, Shore ~27A) across the "
        "span, K_phi = 3.2e-5 N m/rad; stopper at 0 deg, feathering limit 65 deg. Derived from "
        "what the joint is built to do: feathered 60 deg by the recovery's middle and back on "
        "the stopper by 60 % of the power stroke at 0.5-2 Hz (docs/model.md §10.7); the paper "
        "states none of these values.",
        {**CONSISTENT, **TRO2016_JOINT},
    ),
    "tro2016-strip": (
        "tro2016's earlier, estimated joint, kept as a variant: a 5 mm long, 1 mm thick strip of "
        "a Shore-60A elastomer (E = 3.6 MPa by Gent's relation), K_phi = 2.7e-3 N m/rad, limit "
        "80 deg (the [feathering] defaults). 84 times stiffer than tro2016: it feathers 3-26 deg "
        "at 0.5-2 Hz (docs/model.md §10.7).",
        {**CONSISTENT, "fins.kind": "feathering", "actuation.recovery_ratio": 1.0},
    ),
    "tro2016-soft": (
        "tro2016-strip with a softer printed elastomer, E = 1.0 MPa (Shore ~27A by Gent's "
        "relation): K_phi 3.6 times lower, 7.5e-4 N m/rad.",
        {**CONSISTENT, "fins.kind": "feathering", "actuation.recovery_ratio": 1.0,
         "feathering.joint_modulus": 1.0e6},
    ),
    "tro2016-long": (
        "tro2016-strip with a 10 mm joint: the same strip twice as long, so K_phi halves "
        "(1.35e-3 N m/rad) and the hinge line moves 2.5 mm further above the plate "
        "(docs/model.md §10.7).",
        {**CONSISTENT, "fins.kind": "feathering", "actuation.recovery_ratio": 1.0,
         "feathering.joint_length": 10e-3},
    ),
    "aim2013-two-direction": (
        "The aim2013 fin's 0.5 mm plastic sheet flexible along span and chord (docs/model.md "
        "§12.8): 5 rays of 6 segments per fin, converged to 0.2 % in speed (§12.9), on the "
        "consistent joint rule (D12); the sheet isotropic (plate.modulus_ratio = 1, Poisson's "
        "ratio 0.4), its spanwise EI the chain's. C_D, C_L, C_M are the body's estimates (D10), "
        "not fitted to the fin: they stay.",
        {**CONSISTENT, "fins.kind": "two_direction", "fins.segments": 6, "plate.rays": 5},
    ),
    "aim2013-caudal": (
        "The paper's robot with its caudal fin, which the paper leaves out (Sec. III-A) and "
        "names as future work: the aim2013 body and pectoral fins and a flexible 50 x 60 mm, "
        "1 mm LDPE tail beating +-30 deg at 1.5 Hz with Lighthill's reactive force. The paper "
        "gives no tail dimensions: each value is pecfin's estimate (docs/model.md §11.1). "
        "Every chain, the pectoral fins' too, on the consistent joint rule (D12).",
        {**CONSISTENT, "caudal.present": True},
    ),
    "aim2013-tail": (
        "aim2013-caudal swimming by its tail alone: both pectoral fins held folded back along "
        "the hull at 80 deg (docs/model.md §11).",
        {**CONSISTENT, "caudal.present": True, "actuation.pectoral": "held", "actuation.hold_left": 80.0,
         "actuation.hold_right": 80.0},
    ),
}


def preset(name: str = "aim2013") -> Config:
    """A shipped parameter set as a :class:`~pecfin.model.config.Config`.

    Parameters
    ----------
    name : str, default "aim2013"
        A key of :data:`PRESETS`: ``"aim2013"`` (every value the paper states, the rest
        estimated from stated physics, docs/model.md §9, D10) or ``"aim2013-printed"`` (the
        paper's fitted C_D, C_L, C_M as printed).

    Returns
    -------
    Config
        Named after the preset.

    Raises
    ------
    ConfigError
        For an unknown name.

    Examples
    --------
    >>> import pecfin
    >>> pecfin.preset("aim2013-printed").coefficients.drag
    1820.0
    """
    if name not in PRESETS:
        raise ConfigError("preset", name, f"one of {', '.join(PRESETS)}")
    return Config(name=name).replace(PRESETS[name][1])
