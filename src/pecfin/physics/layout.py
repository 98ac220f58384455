"""The one declaration of the parameter array ``p``, the state ``y`` and the diagnostics.

MuJoCo's idea (its X-macro field lists): every field is written once, with its size and unit,
and everything else is generated from these tables - the index constants the compiled
kernels read (:data:`ROBOT`, :data:`PART`), the packing of ``p`` in :func:`pack`, the state's
slices (:class:`StateLayout`) and the integrator's Newton structure. No offset is computed
by hand anywhere else.

``p`` (float64) is ``[robot block | one block per part | arrays | sampled-profile table]``.
A block holds its scalar fields in table order, then one slot per array field giving the
array's absolute offset in ``p`` (arrays have per-part sizes: n segments, k elements).

The state is ``y = [X, Y, psi, u, v, r, angles of every part, rates of every part,
energy integrals]``: positions before velocities (the Newton structure relies on it), each
part's n segment angles theta_i [rad] and rates [rad/s] in part order, and - if the model
carries them - the energy integrals [J] (docs/model.md, "Energy").
"""
from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np


class Field(NamedTuple):
    """One entry of a block: name, unit, meaning, and size ("1" or the count it scales with)."""
    name: str
    unit: str
    doc: str
    size: str = "1"


#: the robot's block: body, fluid, and where the parts are
ROBOT_FIELDS = (
    Field("n_parts", "-", "appendages in the assembly (docs/model.md, 'The robot as an assembly')"),
    Field("formulation", "-", "0: coupled (docs/model.md D7), 1: paper (D8)"),
    Field("energy_at", "-", "offset of the energy integrals in the state, -1 if none"),
    Field("n_dof", "-", "generalised velocities: u, v, r and every part's joint rates"),
    Field("max_n", "-", "largest segment count of any part (workspace size)"),
    Field("recursive", "-", "1: the chains by the O(n) articulated-body recursion, 0: by the "
          "dense assembly (docs/model.md §5.6)"),
    Field("rho", "kg/m^3", "water density"),
    Field("m_b", "kg", "body mass without the fins (D0)"),
    Field("m_x", "kg", "m_b + m_ax, Eq. (12)"),
    Field("m_y", "kg", "m_b + m_ay, Eq. (13)"),
    Field("I_z", "kg m^2", "I_b + I_az, Eq. (14)"),
    Field("Y_rdot", "kg m", "sway-yaw added-mass coupling (docs/model.md §2; 0 in 'paper')"),
    Field("S_A", "m^2", "reference area of the body forces, Eqs. (29)-(30)"),
    Field("C_D", "-", "drag coefficient, Eq. (29)"),
    Field("C_L", "-", "lift coefficient, Eq. (30)"),
    Field("C_M", "kg m^2", "yaw damping coefficient, Eq. (31)"),
    Field("lift_bounded", "-", "1: bounded lift law g(beta) = sin(2 beta)/2 (D9), 0: Eq. (30)"),
    Field("tow", "-", "1: tow mode, the body's velocity (u, v, r) held at its initial value "
          "(docs/model.md §10.6); 0: free swimming"),
    Field("current_x", "m/s", "uniform water current, world X (docs/model.md D14)"),
    Field("current_y", "m/s", "uniform water current, world Y (D14)"),
    Field("parts", "-", "offset in p of each part's block", "n_parts"),
)

#: one appendage: a chain of n rigid segments, its mount, hydrodynamics and servo
PART_FIELDS = (
    Field("kind", "-", "what the part is: 0 a planar chain of rigid segments, 1 a rigid plate "
          "on a feathering joint (docs/model.md §10; n is 1, the feathering angle, or 0 when "
          "locked), 2 a fin flexible in two directions, m rays of n/m segments (§12)"),
    Field("n", "-", "segments of the chain (of all its rays: m times the segments per ray)"),
    Field("k", "-", "Gauss-Legendre blade elements per segment (docs/model.md §4)"),
    Field("theta_at", "-", "offset of the segment angles in the state"),
    Field("omega_at", "-", "offset of the segment rates in the state"),
    Field("col", "-", "index of the first joint rate among the generalised velocities"),
    Field("mount_x", "m", "root (joint 1) in body axes, x"),
    Field("mount_y", "m", "root (joint 1) in body axes, y"),
    Field("mount_cos", "-", "cos of the span's direction at theta = 0, from +x (D3)"),
    Field("mount_sin", "-", "sin of that direction"),
    Field("sigma", "-", "+1: theta counter-clockwise (left fin), -1: clockwise (right fin)"),
    Field("chord", "m", "chord c (vertical)"),
    Field("seg_len", "m", "segment length l = span/n"),
    Field("m1", "kg", "segment inertia on its twist: spanwise mass (chain.segment_inertia)"),
    Field("m2", "kg", "normal mass, structural + added (D13)"),
    Field("kc", "kg m", "normal-rotation coupling"),
    Field("ki", "kg m^2", "rotational inertia about the pivot"),
    Field("m_p", "kg", "m_p of Eq. (27), the root force of the paper formulation (D8)"),
    Field("m_seg", "kg", "structural mass of one segment"),
    Field("servo", "-", "0: commanded (theta_hold, omega_hold), 1: strokes (D11), 2: sampled "
          "table, 3: a set-point theta_hold followed by the servo model (D15), 4: a sine "
          "beat_bias + beat_amplitude sin(2 pi f (t - t_origin)) (the caudal fin, docs/model.md "
          "§11.2)"),
    Field("frequency", "Hz", "frequency f: of the power stroke (D11) or of the sine (servo 4)"),
    Field("beat_amplitude", "rad", "amplitude of the sine (servo 4)"),
    Field("beat_bias", "rad", "bias of the sine (servo 4): the angle it oscillates about"),
    Field("ratio", "-", "recovery/power stroke duration ratio"),
    Field("theta_a", "rad", "power stroke start angle"),
    Field("theta_b", "rad", "power stroke end angle"),
    Field("theta_c", "rad", "recovery stroke end angle (= theta_a but in the cycle where a "
          "stepped command changes the start angle, D11)"),
    Field("t_origin", "s", "stroke phase origin: a cycle starts at t_origin + k T_c (0 for "
          "open-loop runs; a stepped command restarts the cycle, D11)"),
    Field("track_t0", "s", "servo model (servo = 3): time the set-point theta_hold was given"),
    Field("track_s0", "rad", "servo model: servo angle at track_t0"),
    Field("track_w0", "rad/s", "servo model: servo rate at track_t0"),
    Field("servo_accel", "rad/s^2", "servo model: acceleration limit (D15; also how a sampled "
          "profile's servo stops beyond its samples)"),
    Field("servo_rate", "rad/s", "servo model: rate limit, the servo's top speed (D15)"),
    Field("blend_t0", "s", "sine servo: start of the blend from the previous beat (a Beat "
          "command, docs/control.md)"),
    Field("blend_T", "s", "sine servo: the blend's duration (0: no blend)"),
    Field("old_frequency", "Hz", "sine servo: the previous beat's frequency (during a blend)"),
    Field("old_amplitude", "rad", "sine servo: the previous beat's amplitude"),
    Field("old_bias", "rad", "sine servo: the previous beat's bias"),
    Field("old_origin", "s", "sine servo: the previous beat's t_origin"),
    Field("theta_hold", "rad", "commanded servo angle (held when not beating)"),
    Field("omega_hold", "rad/s", "commanded servo rate (0 when held; a controller stepping the "
          "simulation may set both between steps)"),
    Field("table_at", "-", "offset of the sampled profile table (servo = 2)"),
    Field("table_column", "-", "this part's column of the table"),
    # a feathering plate (kind 1, docs/model.md §10): span seg_len, chord, mass m_seg, and
    # K_S[0], K_D[0] the feathering joint's stiffness and damping
    Field("plate_zcp", "m", "centre of pressure's distance from the hinge line along the chord"),
    Field("plate_zmid", "m", "mid-chord's distance from the hinge line along the chord"),
    Field("plate_ma", "kg", "the plate's added mass on its normal motion (strip theory)"),
    Field("plate_Ia", "kg m^2", "the plate's added inertia about the hinge line"),
    Field("plate_aoa", "-", "angle of attack of the coefficients: 0 between the flow and the "
          "plate, 1 between the flow and the span in the span-normal plane"),
    Field("phi_stop", "rad", "lower bound of phi: the stopper's angle, or -phi_limit with the "
          "stopper removed"),
    Field("phi_limit", "rad", "feathering limit: phi <= phi_limit"),
    Field("contact_k", "N m/rad", "stiffness of the stopper and limit contacts (penalty)"),
    Field("contact_c", "N m s/rad", "damping of the stopper and limit contacts"),
    # the caudal fin (docs/model.md §11)
    Field("te_mass", "kg/m", "Lighthill's virtual mass per unit length at the trailing edge "
          "(the last segment's tip), beta pi rho c^2 / 4: the reactive force there "
          "(docs/model.md §11.3); 0: no reactive term"),
    Field("tail_law", "-", "1: the fluid force of the caudal fin's own law (cross-flow drag and "
          "Blasius friction, physics/hydro/tail.py, docs/model.md §11.3) in place of the blade "
          "elements of Eqs. (15)-(18); 0: the blade elements"),
    Field("crossflow_cd", "-", "tail law: cross-flow drag coefficient C_Dc of the normal force "
          "-1/2 rho c C_Dc |w_n| w_n"),
    Field("friction_k", "kg m^-2.5 s^-0.5", "tail law: Blasius friction per unit length "
          "-friction_k c w_s sqrt(|w_s|), friction factor x 1.328 rho sqrt(nu / L)"),
    Field("rigid_root", "-", "1: joint 1 is rigid, the first segment turns with the servo "
          "(a rigid fin, docs/model.md §11.4); 0: a spring-damper joint"),
    Field("caudal", "-", "1: the part is the caudal fin, its fluid force is also reported as "
          "the caudal diagnostics"),
    # the two-direction fin (kind 2, docs/model.md §12): m rays across the chord
    Field("rays", "-", "m, the rays across the chord (1 for every other kind)"),
    Field("chord_rigid", "-", "1: the chord held straight, a constraint (docs/model.md §12.8)"),
    Field("plate_D2", "N m", "the plate's chordwise rigidity D2 (Eq. P2; 0: no chordwise energy)"),
    Field("plate_nu12", "-", "its Poisson coupling D12/D2 (Eq. P3)"),
    Field("plate_D66", "N m", "its twist rigidity D66 (Eq. P2; 0 with the chord held straight)"),
    Field("K_S", "N m/rad", "joint stiffness per joint, ray by ray, Eq. (25), D12", "joints"),
    Field("K_D", "N m s/rad", "joint damping per joint, D12", "joints"),
    Field("nodes", "-", "quadrature nodes on [0, 1]", "k"),
    Field("weights", "-", "quadrature weights on [0, 1]", "k"),
    Field("ray_width", "m", "strip width b_j of each ray, its blade elements' chord (P1)", "rays"),
    Field("ray_height", "m", "height z_j of each ray above mid-chord (roll, pitch)", "rays"),
    Field("ray_inertia", "kg, kg, kg m, kg m^2", "each ray's dry (m1, m2, kc, ki), D13", "4 rays"),
    Field("plate_A", "kg/m", "the water's sectional added mass, m x m (Eq. P8)", "rays^2"),
)

#: part kinds (layout field ``kind``)
PART_CHAIN = 0.0
PART_PLATE = 1.0
PART_RAYS = 2.0

#: the body's part of the state
BODY_STATE = (
    Field("X", "m", "position of C, inertial"), Field("Y", "m", "position of C, inertial"),
    Field("psi", "rad", "heading"), Field("u", "m/s", "surge velocity relative to the water, body axes (D14)"),
    Field("v", "m/s", "sway velocity relative to the water, body axes (D14)"), Field("r", "rad/s", "yaw rate"),
)

#: the energy integrals at the end of the state (when the model carries them)
ENERGY_STATE = (
    Field("W_servo", "J", "servo work"), Field("E_diss", "J", "joint dissipation"),
    Field("W_water", "J", "work done on the water"),
    Field("W_servo_positive", "J", "servo work counting positive power only"),
)

#: each part's share of the state, one entry per segment (:meth:`StateLayout.angles`,
#: :meth:`StateLayout.rates`)
CHAIN_STATE = (
    Field("theta", "rad", "segment angle in body axes from the mount's direction, positive "
          "with the tip moving aft (docs/model.md D3)", "n"),
    Field("omega", "rad/s", "segment angle rate", "n"),
)

#: what each part's servo gives at a time t, in part order (physics.actuation.servo_angles)
SERVO_OUTPUT = (
    Field("theta0", "rad", "servo arm angle theta_0 (docs/model.md D2)"),
    Field("thetadot0", "rad/s", "servo arm rate"),
)

#: outputs of :func:`pecfin.physics.dynamics.evaluate` besides the state derivative
DIAGNOSTIC_FIELDS = (
    Field("fin_fx", "N", "fins' hydrodynamic force on the robot, body x"),
    Field("fin_fy", "N", "fins' hydrodynamic force, body y"),
    Field("fin_mz", "N m", "its moment about C"),
    Field("body_fx", "N", "body drag + lift, x (Eqs. 32-33)"),
    Field("body_fy", "N", "body drag + lift, y"),
    Field("body_mz", "N m", "yaw damping moment (Eq. 31)"),
    Field("p_servo", "W", "servo power sum M_1 thetadot_0"),
    Field("p_diss", "W", "joint dissipation sum K_D (dthetadot)^2"),
    Field("p_water", "W", "power given to the water"),
    Field("p_servo_positive", "W", "servo power counting positive parts only"),
    Field("fin_fz", "N", "parts' hydrodynamic force, vertical (feathering plates, two-direction "
          "fins; diagnostic: the body stays planar, docs/model.md §10.4, §12.8)"),
    Field("fin_mx", "N m", "its roll moment about C (diagnostic)"),
    Field("fin_my", "N m", "its pitch moment about C (diagnostic)"),
    Field("caudal_fx", "N", "the caudal fin's hydrodynamic force on the robot, body x "
          "(blade elements and reactive force; part of fin_fx, docs/model.md §11)"),
    Field("caudal_fy", "N", "the caudal fin's hydrodynamic force, body y"),
    Field("caudal_mz", "N m", "its moment about C"),
    Field("reactive_fx", "N", "Lighthill's reactive force at the trailing edges, body x "
          "(part of fin_fx, docs/model.md §11.3)"),
    Field("reactive_fy", "N", "the reactive force, body y"),
    Field("reactive_mz", "N m", "its moment about C"),
)


class Block:
    """Index constants of one block, generated from its fields.

    ``at`` is a namedtuple of ints (numba reads a global namedtuple as constants): scalars
    at their own index, array fields at the slot holding the array's offset in ``p``.
    """

    def __init__(self, name: str, fields):
        self.fields = tuple(fields)
        self.scalars = tuple(f for f in self.fields if f.size == "1")
        self.arrays = tuple(f for f in self.fields if f.size != "1")
        names = [f.name for f in self.scalars] + [f.name for f in self.arrays]
        self.at: Any = namedtuple(name, names)(*range(len(names)))   # fields made at run time
        self.size = len(names)
        self.scalar_names = tuple(f.name for f in self.scalars)
        self.array_names = tuple(f.name for f in self.arrays)


_ROBOT = Block("RobotIndex", ROBOT_FIELDS)
_PART = Block("PartIndex", PART_FIELDS)
#: index constants of the robot block (absolute: the block starts at 0)
ROBOT = _ROBOT.at
#: index constants of a part block, relative to the block's offset
PART = _PART.at
#: indices of the body state and of the diagnostics
STATE = namedtuple("StateIndex", [f.name for f in BODY_STATE])(*range(len(BODY_STATE)))
DIAG = namedtuple("DiagIndex", [f.name for f in DIAGNOSTIC_FIELDS])(*range(len(DIAGNOSTIC_FIELDS)))
N_BODY = len(BODY_STATE)
N_ENERGY = len(ENERGY_STATE)
N_DIAG = len(DIAGNOSTIC_FIELDS)
DIAGNOSTICS = tuple(f.name for f in DIAGNOSTIC_FIELDS)
DIAGNOSTIC_UNITS = {f.name: f.unit for f in DIAGNOSTIC_FIELDS}

# body state indices by name, for the kernels (numba folds them as constants)
X, Y, PSI, U, V, R = STATE.X, STATE.Y, STATE.psi, STATE.u, STATE.v, STATE.r


def _fill(block: Block, values: dict, arrays: dict, head: np.ndarray, tail: list, at: int,
          where: int) -> int:
    """Write a block's scalars at ``where`` and append its arrays at ``at``; new ``at``."""
    try:
        head[where:where + len(block.scalars)] = [values[k] for k in block.scalar_names]
        for k, slot in zip(block.array_names, range(len(block.scalars), block.size)):
            a = np.asarray(arrays[k], dtype=float).ravel()
            head[where + slot] = at
            tail.append(a)
            at += a.size
    except KeyError as exc:
        raise KeyError(f"layout: no value for {exc.args[0]!r} in the {type(block.at).__name__} "
                       "block") from None
    return at


def pack(robot: dict, parts: list[dict], table: np.ndarray | None = None) -> np.ndarray:
    """The parameter array from the robot's values and one dict per part (scalars and arrays
    by field name). Offsets (``parts``, the array slots, ``table_at``) are filled here."""
    n_parts = len(parts)
    head_size = _ROBOT.size + n_parts * _PART.size
    head = np.zeros(head_size)
    tail: list[np.ndarray] = []
    starts = [_ROBOT.size + i * _PART.size for i in range(n_parts)]
    at = head_size
    at = _fill(_ROBOT, dict(robot, n_parts=n_parts), {"parts": starts}, head, tail, at, 0)
    table_at = at + sum(np.size(d[k]) for d in parts for k in _PART.array_names)
    for start, d in zip(starts, parts):
        d = dict(d, table_at=d.get("table_at", table_at if table is not None else -1.0))
        at = _fill(_PART, d, d, head, tail, at, start)
    if table is not None:
        tail.append(np.asarray(table, float))
    return np.ascontiguousarray(np.concatenate([head] + tail))


def part_offsets(p: np.ndarray) -> list[int]:
    """Offsets of the part blocks in ``p`` (Python side)."""
    first = int(p[ROBOT.parts])
    return [int(p[first + i]) for i in range(int(p[ROBOT.n_parts]))]


def part_array(p: np.ndarray, a: int, name: str) -> np.ndarray:
    """One array field of the part block at offset ``a`` (a view)."""
    n, m, rigid = int(p[a + PART.n]), int(p[a + PART.rays]), p[a + PART.chord_rigid] == 1.0
    size = {"n": n, "k": int(p[a + PART.k]), "joints": m * n if rigid else n, "rays": m,
            "4 rays": 4 * m, "rays^2": m * m}[_ARRAY_SIZE[name]]
    start = int(p[a + getattr(PART, name)])
    return p[start:start + size]


_ARRAY_SIZE = {f.name: f.size for f in PART_FIELDS if f.size != "1"}


@dataclass(frozen=True)
class StateLayout:
    """Where everything is in the state, generated from the parts' segment counts.

    ``names`` are the parts' names (e.g. 'left', 'right'); ``segments`` their counts.
    """
    names: tuple[str, ...]
    segments: tuple[int, ...]
    energy: bool = True

    @property
    def n_coords(self) -> int:
        """Joint angles of all parts."""
        return sum(self.segments)

    def _start(self, i: int) -> int:
        return sum(self.segments[:i])

    def index(self, part) -> int:
        """Position of a part (by name, or an index passed through) among the parts."""
        if isinstance(part, str):
            if part not in self.names:
                raise KeyError(f"no part {part!r}; parts: {', '.join(self.names)}")
            return self.names.index(part)
        return int(part)

    def angles(self, part=None) -> slice:
        """Slice of the segment angles of one part (by name or index), or of all parts."""
        if part is None:
            return slice(N_BODY, N_BODY + self.n_coords)
        i = self.index(part)
        s = N_BODY + self._start(i)
        return slice(s, s + self.segments[i])

    def rates(self, part=None) -> slice:
        """Slice of the segment angle rates of one part, or of all parts."""
        if part is None:
            return slice(N_BODY + self.n_coords, N_BODY + 2 * self.n_coords)
        i = self.index(part)
        s = N_BODY + self.n_coords + self._start(i)
        return slice(s, s + self.segments[i])

    @property
    def body(self) -> slice:
        return slice(0, N_BODY)

    @property
    def mechanical(self) -> slice:
        """Everything but the energy integrals."""
        return slice(0, N_BODY + 2 * self.n_coords)

    @property
    def energy_slice(self) -> slice | None:
        if not self.energy:
            return None
        s = N_BODY + 2 * self.n_coords
        return slice(s, s + N_ENERGY)

    @property
    def energy_at(self) -> int:
        return N_BODY + 2 * self.n_coords if self.energy else -1

    @property
    def n_state(self) -> int:
        return N_BODY + 2 * self.n_coords + (N_ENERGY if self.energy else 0)

    def newton_structure(self) -> np.ndarray:
        """The state's structure for the integrator's Newton systems (pecfin.solve.radau):
        theta' = thetadot exactly (Eq. 24's chain written first order); X, Y, psi and the
        energy integrals are quadratures no other rate depends on (Eqs. 6-8: the forces are
        in body axes), and nothing depends on X, Y or the energies at all. int64
        [n_pos, n_quad, n_inert, pos..., vel..., quad..., inert..., n_groups, sizes...,
        members...]: the groups are the parts' rates (a part's accelerations read another
        part's states only through the body's accelerations, so the Newton systems split by
        part: docs/model.md §5.6). A water current leaves psi a quadrature: the forces see the
        velocity relative to the water, in body axes (docs/model.md D14)."""
        a, r = self.angles(), self.rates()
        pos = list(range(a.start, a.stop))
        vel = list(range(r.start, r.stop))
        e = self.energy_slice
        energy = [] if e is None else list(range(e.start, e.stop))
        quad = [X, Y, PSI] + energy
        inert = [X, Y] + energy
        # each part's rates are a group: a part's accelerations depend on another part's
        # states only through the body's accelerations (docs/model.md §5.6)
        groups = [list(range(self.rates(i).start, self.rates(i).stop))
                  for i in range(len(self.names)) if self.segments[i] > 0]
        tail = [len(groups)] + [len(g) for g in groups] + sum(groups, [])
        return np.array([len(pos), len(quad), len(inert)] + pos + vel + quad + inert + tail,
                        dtype=np.int64)
