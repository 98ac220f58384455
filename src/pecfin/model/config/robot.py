"""The robot's sections: water, hull, added mass, fins (pectoral, feathering, caudal, further
appendages) and the body's force coefficients (docs/model.md §1-§6, §10, §11)."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from pecfin.model.config.declare import _p


@dataclass(frozen=True)
class Fluid:
    """The water the robot swims in (docs/model.md §9)."""

    density: float = _p(998.0, "kg/m^3", "fresh water at 20 C (paper: not stated, docs/model.md §9)",
                        lo=0.0, hi=1e5)
    current_x: float = _p(0.0, "m/s", "uniform, steady water current, world X (the paper's tank: "
                          "still water); the robot moves relative to the water, which drifts "
                          "with the current (Galilean, docs/model.md D14)", lo=-10.0, hi=10.0)
    current_y: float = _p(0.0, "m/s", "uniform, steady water current, world Y (docs/model.md D14)",
                          lo=-10.0, hi=10.0)


@dataclass(frozen=True)
class Body:
    """The rigid body (hull), without its pectoral fins (docs/model.md §1, D0)."""

    mass: float = _p(0.46, "kg", "paper Sec. III-A; body without pectoral fins (docs/model.md D0)",
                     lo=0.0, lo_open=True, hi=1e4)
    inertia: float = _p(6.2e-4, "kg m^2", "uniform ellipsoid 15 x 6.6 cm: m_b (a^2+b^2)/5 "
                        "(paper: not stated)", lo=0.0, lo_open=True, hi=1e4)
    length: float = _p(0.15, "m", "paper Sec. III-A", lo=0.0, lo_open=True, hi=10.0)
    width: float = _p(0.066, "m", "paper Sec. III-A", lo=0.0, lo_open=True, hi=10.0)
    height: float = _p(0.12, "m", "paper Sec. III-A", lo=0.0, lo_open=True, hi=10.0)


@dataclass(frozen=True)
class AddedMass:
    """Added mass of the body: methods or values given directly (docs/model.md §2, D4)."""

    surge_method: str = _p("lamb", "-", "docs/model.md D4: Lamb's k1 of a prolate spheroid; 'eq11' "
                           "is the printed Eq. (11)", choices=("lamb", "eq11"))
    lateral_method: str = _p("ellipsoid", "-", "m_ay, I_az: 'ellipsoid' (Lamb's k2, k') or "
                             "'strip' (Eqs. 9-10); strips overestimate at L/H = 1.25 (docs/model.md §2)",
                             choices=("ellipsoid", "strip"))
    ellipsoid_length: float = _p(0.15, "m", "l_e = body length", lo=0.0, lo_open=True, hi=10.0)
    ellipsoid_diameter: float = _p(0.089, "m", "d_e = sqrt(width x height), same volume as the "
                                   "15 x 6.6 x 12 cm ellipsoid", lo=0.0, lo_open=True, hi=10.0)
    strip_radius: float = _p(0.06, "m", "R of Eqs. (9)-(10): half the body height, the "
                             "dimension normal to sway", lo=0.0, lo_open=True, hi=10.0)
    strip_front: float = _p(0.075, "m", "x1 of Eqs. (9)-(10), from C (nose)", lo=-10.0, hi=10.0)
    strip_rear: float = _p(-0.075, "m", "x2 of Eqs. (9)-(10), from C (tail)", lo=-10.0, hi=10.0)
    sway_yaw_coupling: bool = _p(True, "-", "keep the strips' Y_rdot = -pi rho R^2 (x1^2-x2^2)/2 "
                                 "(coupled formulation only; zero for the ellipsoid)")
    surge: float | None = _p(None, "kg", "m_ax given directly (overrides surge_method)",
                             lo=0.0, hi=1e4, optional=True)
    sway: float | None = _p(None, "kg", "m_ay given directly", lo=0.0, hi=1e4, optional=True)
    yaw: float | None = _p(None, "kg m^2", "I_az given directly", lo=0.0, hi=1e4, optional=True)


@dataclass(frozen=True)
class Fins:
    """The two pectoral fins, each a chain of rigid segments joined by torsional springs and
    dampers, loaded by blade elements (docs/model.md §4, §5)."""

    present: bool = _p(True, "-", "False removes both fins (coast-down studies)")
    segments: int = _p(3, "-", "n, paper Sec. III-A", lo=1, hi=64)
    quadrature_points: int | None = _p(None, "-", "Gauss-Legendre blade elements per segment "
                                       "(default: from quadrature_per_fin, docs/model.md §4)",
                                       lo=1, hi=32, optional=True)
    quadrature_per_fin: int = _p(12, "-", "blade elements per chain when quadrature_points is "
                                 "unset: ceil(quadrature_per_fin / n) per segment (docs/model.md "
                                 "§4: the steady metrics within 3e-4 of 8 per segment; 4 per "
                                 "segment at n = 3 as before)", lo=1, hi=128)
    span: float = _p(0.045, "m", "S, paper Sec. III-A (at least a micrometre: shorter segments "
                     "make K_S = EI/l overflow)", lo=1e-6, hi=10.0)
    chord: float = _p(0.03, "m", "c, paper Sec. III-A", lo=1e-6, hi=10.0)
    mass: float = _p(6.2e-4, "kg", "one fin: LDPE 920 kg/m^3 x 45 x 30 x 0.5 mm (paper: not "
                     "stated)", lo=0.0, hi=1e4)
    bending_stiffness: float = _p(7.8e-5, "N m^2", "EI = K_S l with the paper's K_S = 5.2e-3 "
                                  "N m/rad at n = 3 (Eq. 25, docs/model.md D12); E = 0.25 GPa at "
                                  "h = 0.5 mm", lo=0.0, hi=1e6)
    damping: float = _p(8.55e-6, "N m^2 s", "b = K_D l with the paper's K_D = 5.7e-4 N m s/rad "
                        "at n = 3 (docs/model.md D12)", lo=0.0, hi=1e6)
    joint_rule: str = _p("equal", "-", "how EI and b become joint constants (docs/model.md "
                         "D12): 'equal': K_S = EI/l, K_D = b/l at every joint, the paper's n = 3 "
                         "fin (Eq. 25; the paper fitted C_D, C_L, C_M with it, Sec. III; first "
                         "order in 1/n); 'consistent': the clamped end of a Hencky bar chain, the root "
                         "spring standing for the first half segment, K_1 = 2 EI/l, K_D,1 = "
                         "2 b/l (second order in 1/n)", choices=("equal", "consistent"))
    root_stiffness_scale: float = _p(1.0, "-", "joint-1 (root) stiffness as a multiple of the "
                                     "joint rule's K_1 (EI/l 'equal', 2 EI/l 'consistent'); "
                                     "its damping keeps the rule's K_D,1", lo=0.0, hi=1e6)
    root_x: float = _p(0.02, "m", "x_f: fin root ahead of C (paper: not stated, docs/model.md D1)",
                       lo=-10.0, hi=10.0)
    root_y: float = _p(0.033, "m", "y_f: half the body width (paper: not stated, docs/model.md D1)",
                       lo=0.0, lo_open=True, hi=10.0)
    added_mass_model: str = _p("strip", "-", "'strip': 1/4 rho pi c^2 per unit span on the "
                               "normal velocity (docs/model.md D13); 'eq27': the paper's 1/4 rho pi l^2 c "
                               "per segment", choices=("strip", "eq27"))
    kind: str = _p("chain", "-", "'chain': the flexible fin, a chain of rigid segments "
                   "(docs/model.md §5); 'feathering': a rigid plate of the same span, chord and "
                   "mass on a passive feathering joint ([feathering], docs/model.md §10); "
                   "'two_direction': flexible along span and chord, m rays of n segments "
                   "([plate], docs/model.md §12)", choices=("chain", "feathering", "two_direction"))
    paper_segment_inertia: str = _p("lumped", "-", "paper formulation only: 'lumped': m_p of "
                                    "Eq. (27) lumped at mid-segment in the chain's rotation; "
                                    "'structural': the rod's I_p = m l^2/3 (Eq. 28) in the "
                                    "rotation, m_p only in the root force (docs/model.md D8)",
                                    choices=("lumped", "structural"))


@dataclass(frozen=True)
class Feathering:
    """The passive feathering joint of a rigid-plate fin (``fins.kind = "feathering"``,
    docs/model.md §10). The flexible joint is a thin strip along the plate's upper edge: its
    bending about the hinge line is the feathering. The defaults are the estimated strip of
    the preset ``tro2016-strip``; ``tro2016`` derives a softer joint and a 65 deg limit from
    the feathering timing (docs/model.md §10.7)."""
    locked: bool = _p(False, "-", "true: the joint is rigid (phi = 0, the rigid-joint fin)")
    joint_length: float = _p(5e-3, "m", "L_j, the strip's free length across the hinge line, "
                             "between servo arm and plate (pecfin's estimate, docs/model.md §10.7)",
                             lo=0.0, lo_open=True, hi=1.0)
    joint_width: float = _p(0.045, "m", "w_j, the strip's width along the hinge line: the fin's "
                            "span (pecfin's estimate)", lo=0.0, lo_open=True, hi=10.0)
    joint_thickness: float = _p(1e-3, "m", "t_j, the strip's thickness (pecfin's estimate: a "
                                "printable 1 mm)", lo=0.0, lo_open=True, hi=1.0)
    joint_modulus: float = _p(3.6e6, "Pa", "E_j: a Shore-60A printed elastomer by Gent's "
                              "hardness-modulus relation (pecfin's estimate, docs/model.md §10.7)",
                              lo=0.0, lo_open=True, hi=1e12)
    stiffness: float | None = _p(None, "N m/rad", "K_phi given directly (default: E_j w_j t_j^3 "
                                 "/ (12 L_j), the strip in bending, docs/model.md §10.3)",
                                 lo=0.0, lo_open=True, hi=1e6, optional=True)
    damping_time: float = _p(0.11, "s", "K_D/K_S of the joint, a Kelvin-Voigt retardation time: "
                             "the aim2013 fin's 5.7e-4/5.2e-3 (pecfin's estimate)",
                             lo=0.0, hi=1e3)
    damping: float | None = _p(None, "N m s/rad", "K_D given directly (default: damping_time x "
                               "K_phi)", lo=0.0, hi=1e6, optional=True)
    hinge_position: float | None = _p(None, "-", "the hinge line across the chord, as a fraction "
                                      "of the chord below the plate's upper edge (default: "
                                      "-L_j/(2c), the strip's middle above the plate)",
                                      lo=-10.0, hi=1.0, optional=True)
    pressure_centre: float = _p(0.5, "-", "where the normal force acts across the chord, as a "
                                "fraction below the upper edge: mid-chord, a uniform load "
                                "(docs/model.md §10.4)", lo=0.0, hi=1.0)
    added_inertia: float | None = _p(None, "kg m^2", "the plate's added inertia about the hinge "
                                     "line (default: strip theory, 1/4 rho pi c^2 S z_mid^2 + "
                                     "rho pi c^4 S/128)", lo=0.0, hi=1e4, optional=True)
    angle_of_attack: str = _p("plate", "-", "what angle the force coefficients use: 'plate', "
                              "between the flow and the plate; 'span', between the flow and "
                              "the span with the chordwise flow unseen (the AIM 2013 rule, "
                              "docs/model.md §10.4)", choices=("plate", "span"))
    stopper: bool = _p(True, "-", "the stopper that holds the plate broadside in the power "
                       "stroke; false: the joint feathers both ways, up to +-limit")
    stopper_angle: float = _p(0.0, "deg", "where the stopper holds the plate (0: broadside)",
                              lo=-80.0, hi=80.0)
    limit: float = _p(80.0, "deg", "feathering limit: the plate stops short of lying flat "
                      "(pecfin's estimate)", lo=0.0, lo_open=True, hi=90.0, hi_open=True)
    contact_stiffness: float = _p(2.0, "N m/rad", "penalty stiffness of stopper and limit: "
                                  "penetration under the ~5e-3 N m peak feathering moment "
                                  "below 0.2 deg (docs/model.md §10.3)", lo=0.0, lo_open=True,
                                  hi=1e6)
    contact_damping_ratio: float = _p(1.0, "-", "contact damping as a fraction of critical "
                                      "for the plate's inertia about the hinge", lo=0.0, hi=100.0)


@dataclass(frozen=True)
class Plate:
    """The fin flexible in two directions (``fins.kind = "two_direction"``, docs/model.md §12):
    m rays across the chord, each a chain of ``fins.segments`` segments; the sheet an
    orthotropic Kirchhoff plate whose spanwise rigidity is fins.bending_stiffness per chord,
    B1 = EI/c (so the chord held straight is today's chain), with the chordwise and twist
    rigidities from the ratios below (the thickness cancels) or given directly."""

    rays: int = _p(5, "-", "m, rays across the chord (the edge rays carry half strips, "
                   "docs/model.md §12.2); the chordwise study's convergence sets it", lo=1, hi=33)
    modulus_ratio: float = _p(1.0, "-", "E2/E1, the chordwise over the spanwise Young's "
                              "modulus: 1 for the robot's isotropic plastic sheet; the "
                              "orthotropic ratio of the chordwise study", lo=0.0, hi=1e6)
    poisson: float = _p(0.4, "-", "nu12, the chordwise contraction under spanwise stress: "
                        "polyethylene's 0.4-0.45 (pecfin's estimate; Leissa's tables use 0.3)",
                        lo=0.0, hi=0.5, hi_open=True)
    shear_ratio: float | None = _p(None, "-", "G12/E1 (default Huber's sqrt(E2/E1)/(2 (1 + "
                                   "nu12 sqrt(E2/E1))) for an orthotropic sheet, the isotropic "
                                   "1/(2 (1 + nu)) at E2 = E1; docs/model.md §12.8)",
                                   lo=0.0, lo_open=True, hi=1e6, optional=True)
    chordwise_rigidity: float | None = _p(None, "N m", "D2 given directly (default: B1 "
                                          "modulus_ratio / (1 - nu12^2 modulus_ratio), Eq. P2)",
                                          lo=0.0, hi=1e6, optional=True)
    twist_rigidity: float | None = _p(None, "N m", "D66 given directly (default: B1 "
                                      "shear_ratio, Eq. P2)", lo=0.0, lo_open=True, hi=1e6,
                                      optional=True)
    chord_rigid: bool = _p(False, "-", "true: the chord held straight, a constraint (the rays "
                           "share one chain's state; docs/model.md §12.8): today's chain")


@dataclass(frozen=True)
class Coefficients:
    """Body drag, lift and yaw damping, Eqs. (29)-(36) (docs/model.md §6, D9, D10)."""

    area: float = _p(6.2e-3, "m^2", "S_A: frontal area of the 6.6 x 12 cm ellipse, pi/4 w h",
                     lo=0.0, hi=100.0)
    drag: float = _p(0.45, "-", "C_D: ellipsoid of fineness 1.7 at Re ~ 1e4 (~0.3) plus "
                     "appendages, sphere ~0.47 as upper bound (docs/model.md D10)", lo=0.0, hi=1e6)
    lift: float = _p(3.6, "1/rad", "C_L: Jones' low-aspect-ratio lift slope pi AR/2 of the side "
                     "profile (AR = 1.0, area 0.0141 m^2), referred to S_A", lo=0.0, hi=1e6)
    yaw_damping: float = _p(1.1e-3, "kg m^2", "C_M: cross-flow drag (C_d = 1.2) of 12 cm high "
                            "strips rotating about C: rho C_d h L^4 / 64", lo=0.0, hi=1e6)
    lift_law: str = _p("bounded", "-", "'bounded': C_L sin(2 beta)/2, equal to C_L beta for small "
                       "beta (docs/model.md D9); 'linear': Eq. (30) as printed",
                       choices=("bounded", "linear"))


@dataclass(frozen=True)
class Caudal:
    """The caudal fin: a vertical plate at the tail, beaten by a servo about the vertical axis,
    rigid or a flexible chain pointing aft (docs/model.md §11). The paper's robot has one
    but leaves it out; its dimensions here are estimates, each with its reasoning."""

    present: bool = _p(False, "-", "True mounts the caudal fin (the paper's robot has one, not "
                       "modelled there: Sec. III-A)")
    kind: str = _p("flexible", "-", "'flexible': a chain of segments with joint springs and "
                   "dampers, as the pectoral fins (docs/model.md §5); 'rigid': one rigid plate "
                   "turned by the servo (§11.4)", choices=("flexible", "rigid"))
    segments: int = _p(3, "-", "n of the flexible fin (a rigid fin is one segment)", lo=1, hi=64)
    length: float = _p(0.05, "m", "chordwise length aft of the servo shaft, the chain's span: "
                       "a third of the 15 cm body, as on tail-actuated robotic fish of this "
                       "size (docs/model.md §11.1)", lo=1e-6, hi=10.0)
    height: float = _p(0.06, "m", "vertical extent, the chain's chord: half the 12 cm body "
                       "height (docs/model.md §11.1)", lo=1e-6, hi=10.0)
    mass: float = _p(2.76e-3, "kg", "structural mass: LDPE 920 kg/m^3 x 50 x 60 x 1 mm (the "
                     "pectoral fins' material, twice as thick, §11.1)", lo=0.0, hi=1e4)
    bending_stiffness: float = _p(1.25e-3, "N m^2", "EI = E h t^3 / 12 with E = 0.25 GPa "
                                  "(the pectoral fins' value), h = 60 mm, t = 1 mm: first "
                                  "bending mode in water about 6 Hz, above the beat (§11.1)",
                                  lo=0.0, hi=1e6)
    damping: float = _p(1.37e-4, "N m^2 s", "b: the pectoral fins' ratio b/EI = 0.11 s "
                        "(docs/model.md D12, §11.1)", lo=0.0, hi=1e6)
    mount_x: float | None = _p(None, "m", "servo shaft (joint 1) in body axes, x forward of C; "
                               "at or behind the rear end (default: -body.length/2)",
                               lo=-10.0, hi=10.0, optional=True)
    frequency: float = _p(1.5, "Hz", "tail-beat frequency f_c", lo=0.0, lo_open=True, hi=20.0)
    amplitude: float = _p(30.0, "deg", "beat amplitude A: theta_c = bias + A sin(2 pi f_c t)",
                          lo=0.0, hi=85.0)
    bias: float = _p(0.0, "deg", "bias angle, positive swinging the tail to port (the robot "
                     "turns to port, docs/model.md §11.2)", lo=-85.0, hi=85.0)
    phase: float = _p(0.0, "deg", "phase phi of the beat: theta_c = bias + A sin(2 pi f_c t + "
                      "phi), t from the start of the run and of the pectoral strokes",
                      lo=-360.0, hi=360.0)
    servo_range: float = _p(60.0, "deg", "the tail servo's range: |bias| + amplitude may not "
                            "exceed it (a standard hobby servo turns +-60 deg)", lo=0.0,
                            lo_open=True, hi=85.0)
    servo_max_rate: float = _p(13.09, "rad/s", "the tail servo's top speed (as "
                               "actuation.servo_max_rate): 2 pi f_c A may not exceed it",
                               lo=0.0, lo_open=True, hi=1.0e4)
    reactive: bool = _p(True, "-", "Lighthill's reactive force at the trailing edge "
                        "(docs/model.md §11.3): the circulatory lift; false: added mass, "
                        "cross-flow drag and friction only")
    hydrodynamics: str = _p("separate", "-", "'separate': acceleration reaction (Brennen's plate "
                            "added mass), circulatory lift (Lighthill's edge term calibrated to "
                            "Helmbold's slope), cross-flow drag and Blasius friction, each once "
                            "(docs/model.md §11.3); 'blade_elements': the tail as first built, the "
                            "pectoral fins' Eqs. (15)-(18) plus the edge term with the strip "
                            "value (lift counted twice, C_T = 0.4 in axial flow)",
                            choices=("separate", "blade_elements"))
    added_mass_factor: float | None = _p(None, "-", "the tail's distributed added mass as a "
                                         "multiple of the strip value rho pi height^2 / 4 per "
                                         "length (default: Brennen 1982's rectangular plate, "
                                         "0.524 at height/length = 1.2; 1 with 'blade_elements')",
                                         lo=0.0, hi=10.0, optional=True)
    reactive_factor: float | None = _p(None, "-", "the edge term's virtual mass per length as a "
                                       "multiple of rho pi height^2 / 4 (default: Helmbold's "
                                       "lift slope, 4 / (2 + sqrt(AR^2 + 4)) = 0.923 at AR = "
                                       "height/length = 1.2; 1, Lighthill's strip value, with "
                                       "'blade_elements')", lo=0.0, hi=10.0, optional=True)
    crossflow_drag: float = _p(1.17, "-", "C_Dc of the cross-flow drag -1/2 rho h C_Dc |w_n| w_n "
                               "per length ('separate'): a rectangular plate of aspect ratio "
                               "1-2 broadside to the flow (Hoerner 1965, Fluid-Dynamic Drag, "
                               "ch. 3)", lo=0.0, hi=10.0)
    friction_factor: float = _p(1.0, "-", "multiple of Blasius's laminar skin friction on the "
                                "tail ('separate'): 1 a towed plate; 1-3 the bracket of "
                                "boundary-layer thinning on an oscillating one (Bone-Lighthill; "
                                "Ehrenstein & Eloy 2013)", lo=0.0, hi=10.0)
    viscosity: float = _p(1.0e-6, "m^2/s", "kinematic viscosity nu of the water in the tail's "
                          "Reynolds number Re_L = |w_s| length / nu (fresh water at 20 C: "
                          "1.00e-6)", lo=0.0, lo_open=True, hi=1.0)


@dataclass(frozen=True)
class Appendage:
    """A further chain mounted on the body, beyond the two pectoral fins (``[[appendages]]``
    tables in TOML): its mount, its structure (unset fields take the ``[fins]`` values) and
    its servo. The equations are those of every chain (docs/model.md, 'The robot as an
    assembly')."""
    name: str = _p("appendage", "-", "name of the part in results and CSV columns")
    mount_x: float = _p(-0.075, "m", "root (joint 1) in body axes, x forward of C",
                        lo=-10.0, hi=10.0)
    mount_y: float = _p(0.0, "m", "root in body axes, y to port", lo=-10.0, hi=10.0)
    mount_angle: float = _p(180.0, "deg", "direction of the span at theta = 0, counter-clockwise "
                            "from +x: 90 a left fin, -90 a right fin, 180 pointing aft",
                            lo=-180.0, hi=180.0)
    sense: int = _p(1, "-", "+1: theta turns the span counter-clockwise, -1: clockwise",
                    lo=-1, hi=1)
    segments: int | None = _p(None, "-", "n (default: fins.segments)", lo=1, hi=64, optional=True)
    span: float | None = _p(None, "m", "span (default: fins.span)", lo=1e-6, hi=10.0,
                            optional=True)
    chord: float | None = _p(None, "m", "chord (default: fins.chord)", lo=1e-6, hi=10.0,
                             optional=True)
    mass: float | None = _p(None, "kg", "structural mass (default: fins.mass)", lo=0.0, hi=1e4,
                            optional=True)
    bending_stiffness: float | None = _p(None, "N m^2", "EI (default: fins.bending_stiffness)",
                                         lo=0.0, hi=1e6, optional=True)
    damping: float | None = _p(None, "N m^2 s", "b (default: fins.damping)", lo=0.0, hi=1e6,
                               optional=True)
    joint_rule: str = _p("consistent", "-", "joint constants from EI and b (fins.joint_rule; "
                         "not inherited: the paper's 'equal' K_S belongs to its fitted n = 3 "
                         "pectoral fin alone, docs/model.md D12)",
                         choices=("equal", "consistent"))
    root_stiffness_scale: float | None = _p(None, "-", "joint-1 stiffness as a multiple of the "
                                            "joint rule's K_1 (default: "
                                            "fins.root_stiffness_scale)", lo=0.0,
                                            hi=1e6, optional=True)
    beats: bool = _p(False, "-", "true: the servo plays the [actuation] strokes; false: it holds "
                     "hold_angle")
    hold_angle: float = _p(0.0, "deg", "servo angle held when not beating", lo=-85.0, hi=85.0)

    def resolved(self, fins: "Fins") -> "Appendage":
        """A copy with every unset structural field taken from ``fins``.

        Parameters
        ----------
        fins : Fins
            The ``[fins]`` section whose values fill the unset (None) fields.

        Returns
        -------
        Appendage
            The same appendage with every structural field set.
        """
        keys = ("segments", "span", "chord", "mass", "bending_stiffness", "damping",
                "root_stiffness_scale")
        return dataclasses.replace(self, **{k: getattr(fins, k) for k in keys
                                            if getattr(self, k) is None})
