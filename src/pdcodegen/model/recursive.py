"""Recursive rigid-body algorithms on a `Chain` (Featherstone's spatial recursions).

- `crba`: M(q) by the composite-rigid-body algorithm;
- `passivity_rnea`: M(q) a_r + C(q, dq) v_r + G(q) by a Newton-Euler pass with a reference
  velocity v_r beside the velocity dq, where C is the Coriolis matrix of the Christoffel symbols
  of M (eq. 2-3): each body adds B(v) v_r with the Christoffel-consistent body factorisation
  B(v) v_r = 1/2 [v x* (I v_r) + v_r x* (I v) - I (v x v_r)] (as Pinocchio's passivityRNEA and
  computeCoriolisMatrix). With v_r = dq it is the ordinary RNEA; note C(q, dq) dq_d is *not*
  RNEA(q, dq, ddq_d)'s velocity product, which is C(q, dq) dq.
- `coriolis_matrix`: C(q, dq), whose column j is passivity_rnea(dq, e_j, 0) without G, by
  composite inertias in base coordinates;
- `gravity`: G(q), the pass at rest;
- `ldl_solve`: x with M x = b by an LDL^T factorisation (the forward dynamics of the kernels).

The algorithms are written once, over an `Algebra`: CasADi SX for the generated kernels, exact
ring elements (`trigpoly.TrigRing`) for the proofs, floats (`FloatAlgebra`) for `init_spec` and
the tests. Only +, -, * (and / in
the LDL^T solve) are used, and exact 0, 1, -1 stay Python ints, so structural zeros of a chain
(axes, DH angles of 0 or 90 degrees) cost no operation in any algebra.

Spatial vectors are pairs of 3-vectors: motion (w, v) = angular velocity and the velocity of
the frame origin; force (n, f) = moment about the frame origin and force. A body's inertia
about its frame origin is (m, h = m c, I_o).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from numbers import Integral

import sympy as sp

from .chain import Chain


class Frames(enum.StrEnum):
    """The coordinates a recursion works in: each body's own, or the base's (cheaper when the
    axes are parallel). A str, so callers may still pass "body" / "world"."""

    BODY = "body"
    WORLD = "world"

# --- scalar arithmetic that skips exact zeros and ones ------------------------------------------


def _exact(x, value: int) -> bool:
    return isinstance(x, Integral) and x == value


def add(a, b):
    if _exact(a, 0):
        return b
    if _exact(b, 0):
        return a
    return a + b


def sub(a, b):
    if _exact(b, 0):
        return a
    if _exact(a, 0):
        return neg(b)
    return a - b


def neg(a):
    return -a


def mul(a, b):
    for x, y in ((a, b), (b, a)):
        if isinstance(x, Integral):
            if x == 0:
                return 0
            if x == 1:
                return y
            if x == -1:
                return neg(y)
    return a * b


def total(terms):
    out = 0
    for t in terms:
        out = add(out, t)
    return out


def dot(a, b):
    return total(mul(x, y) for x, y in zip(a, b, strict=True))


def add3(a, b):
    return [add(x, y) for x, y in zip(a, b, strict=True)]


def scale3(k, a):
    return [mul(k, x) for x in a]


def cross(a, b):
    return [
        sub(mul(a[1], b[2]), mul(a[2], b[1])),
        sub(mul(a[2], b[0]), mul(a[0], b[2])),
        sub(mul(a[0], b[1]), mul(a[1], b[0])),
    ]


def mat_vec(m, x):
    return [dot(row, x) for row in m]


def mat_t_vec(m, x):
    return [dot([m[r][c] for r in range(3)], x) for c in range(3)]


# --- algebras ----------------------------------------------------------------------------------


class Algebra:
    """What a recursion computes with: constants of the chain and the joint coordinates."""

    def __init__(self, chain: Chain):
        self.chain = chain

    def number(self, expr):
        """A constant of the chain; integers stay Python ints (exact 0, 1, -1 cost nothing)."""
        expr = sp.sympify(expr)
        if expr.is_Integer:
            return int(expr)
        return self.constant(expr)

    def constant(self, expr):  # pragma: no cover - each algebra says how
        raise NotImplementedError

    def cos_sin(self, i: int):  # pragma: no cover
        raise NotImplementedError

    def coordinate(self, i: int):  # pragma: no cover
        raise NotImplementedError

    def settle(self, values: list) -> list:
        """Bring intermediate values to a normal form (the exact ring reduces); default: as is."""
        return values

    def settle_matrix(self, rows: list) -> list:
        return [self.settle(row) for row in rows]

    def turn(self, previous, constant, i: int | None, sign: int = 1):
        """The angle after `previous` turned by the constant `constant` and (joint i) sign q_i,
        as an opaque handle with its (cos, sin): `previous` is a handle or None (zero).

        This default composes (cos, sin) pairs by the angle-sum formulas; an algebra that can
        take the cosine of a sum directly (CasADi) overrides it: one sin/cos per frame.
        """
        c, s = (1, 0) if previous is None else previous
        if constant is not None and sp.sympify(constant) != 0:
            ck, sk = self.chain.constants.cos_sin(constant)
            ck, sk = self.number(ck), self.number(sk)
            c, s = sub(mul(c, ck), mul(s, sk)), add(mul(s, ck), mul(c, sk))
        if i is not None:
            cq, sq = self.cos_sin(i)
            sq = sq if sign == 1 else neg(sq)
            c, s = sub(mul(c, cq), mul(s, sq)), add(mul(s, cq), mul(c, sq))
        c, s = self.settle([c, s])
        return (c, s), c, s


class FloatAlgebra(Algebra):
    """Plain floats at one configuration q (tests, numeric checks)."""

    def turn(self, previous, constant, i=None, sign=1):
        import math

        angle = (0.0 if previous is None else previous) + self.chain.value(constant or 0)
        if i is not None:
            angle += sign * self.q[i]
        return angle, math.cos(angle), math.sin(angle)

    def __init__(self, chain: Chain, q):
        super().__init__(chain)
        import math

        self.q = [float(x) for x in q]
        self._trig = [(math.cos(x), math.sin(x)) for x in self.q]

    def constant(self, expr):
        return self.chain.value(expr)

    def cos_sin(self, i):
        return self._trig[i]

    def coordinate(self, i):
        return self.q[i]


# --- one joint's transform ---------------------------------------------------------------------


@dataclass
class _Body:
    mass: object
    h: list
    inertia: list  # 3x3, symmetric: I_o about the frame origin


class _Step:
    """Joint i: parent frame -> joint frame (constant R, p), then the joint's motion."""

    def __init__(self, alg: Algebra, i: int):
        joint = alg.chain.joints[i]
        self.revolute = joint.revolute
        self.axis = [alg.number(a) for a in joint.axis]
        self.rotation = [[alg.number(joint.rotation[r, c]) for c in range(3)] for r in range(3)]
        p = [alg.number(x) for x in joint.translation]
        self.fixed = p
        nonzero = [k for k, a in enumerate(self.axis) if not _exact(a, 0)]
        # a coordinate axis (+-e_k): rotations about it cost 4 products; other axes: Rodrigues
        self.coordinate_axis = (
            (nonzero[0], self.axis[nonzero[0]])
            if len(nonzero) == 1 and isinstance(self.axis[nonzero[0]], Integral)
            else None
        )
        if self.revolute:
            c, s = alg.cos_sin(i)
            self.c, self.s = c, s
            if self.coordinate_axis is not None and self.coordinate_axis[1] == -1:
                self.s = neg(s)
            self.r = p
        else:
            self.slide = scale3(alg.coordinate(i), self.axis)  # in the joint frame
            self.r = add3(p, mat_vec(self.rotation, self.slide))

    def _joint_rotate(self, x, transpose: bool):
        if not self.revolute:
            return list(x)
        c, s = self.c, (neg(self.s) if transpose else self.s)
        if self.coordinate_axis is not None:
            k = self.coordinate_axis[0]
            i, j = (k + 1) % 3, (k + 2) % 3
            out = list(x)
            out[i] = sub(mul(c, x[i]), mul(s, x[j]))
            out[j] = add(mul(s, x[i]), mul(c, x[j]))
            return out
        a = self.axis  # Rodrigues: R x = c x + s (a x x) + (1 - c) (a . x) a
        along = mul(sub(1, c), dot(a, x))
        return add3(add3(scale3(c, x), scale3(s, cross(a, x))), scale3(along, a))

    def to_child(self, x):
        return self._joint_rotate(mat_t_vec(self.rotation, x), transpose=True)

    def to_parent(self, x):
        return mat_vec(self.rotation, self._joint_rotate(x, transpose=False))

    def motion_subspace(self, rate):
        """S rate as (w, v): about or along the axis."""
        along = scale3(rate, self.axis)
        return (along, [0, 0, 0]) if self.revolute else ([0, 0, 0], along)

    def project(self, n, f):
        """S^T (n, f): the joint torque (revolute) or force (prismatic)."""
        return dot(self.axis, n) if self.revolute else dot(self.axis, f)

    def force_to_parent(self, n, f):
        f_parent = self.to_parent(f)
        return add3(self.to_parent(n), cross(self.r, f_parent)), f_parent

    def rotation_to_parent(self):
        """The full rotation child -> parent as a 3x3 list (columns are mapped unit vectors)."""
        columns = [self.to_parent([1 if k == c else 0 for k in range(3)]) for c in range(3)]
        return [[columns[c][r] for c in range(3)] for r in range(3)]


def _bodies(alg: Algebra) -> list[_Body]:
    out = []
    for body in alg.chain.bodies:
        io = body.inertia_at_origin
        out.append(
            _Body(
                mass=alg.number(body.total_mass),
                h=[alg.number(x) for x in body.first_moment],
                inertia=[[alg.number(sp.expand(io[r, c])) for c in range(3)] for r in range(3)],
            )
        )
    return out


def _inertia_times(body: _Body, w, v):
    """The spatial inertia times the motion (w, v): (n, f) = (I_o w + h x v, m v + w x h)."""
    f = add3(scale3(body.mass, v), cross(w, body.h))
    n = add3(mat_vec(body.inertia, w), cross(body.h, v))
    return n, f


def _motion_cross(w1, v1, w2, v2):
    return cross(w1, w2), add3(cross(w1, v2), cross(v1, w2))


def _motion_cross_force(w, v, n, f):
    return add3(cross(w, n), cross(v, f)), cross(w, f)


# --- the algorithms ----------------------------------------------------------------------------


def passivity_rnea(
    alg: Algebra, dq=None, dq_r=None, ddq_r=None, gravity: bool = True, frames: Frames = Frames.BODY
) -> list:
    """M(q) ddq_r + C(q, dq) dq_r (+ G(q)), C Christoffel-consistent; None means zero.

    `dq_r is dq` gives the ordinary RNEA (velocity product v x* I v). Returns the n joint
    torques (forces for prismatic joints). `frames`: body coordinates (`passivity_rnea_body`)
    or base coordinates (`passivity_rnea_world`, cheaper for long chains with parallel axes);
    the two are the same function of their inputs.
    """
    run = passivity_rnea_world if frames == Frames.WORLD else passivity_rnea_body
    tau = run(alg, dq, dq_r, ddq_r, gravity)
    if ddq_r is None or not alg.chain.has_armature:
        return tau
    # the rotor's reflected inertia: diag(armature) ddq_r, no velocity terms (M's diagonal only)
    armature = [alg.number(a) for a in alg.chain.armature]
    return alg.settle([add(t, mul(a, x)) for t, a, x in zip(tau, armature, ddq_r, strict=True)])


def _body_force(alg: Algebra, body: _Body, velocity, reference, acceleration, moving, same):
    """Body i's force (n, f) in the frame its inertia, motions and accelerations are given in.

    With `moving` (dq and dq_r given) and dq_r not dq itself: f = I (a - 1/2 v x v_r) +
    1/2 [v x* (I v_r) + v_r x* (I v)], the factorisation B(v) v_r of the module doc with its two
    I-products on accelerations merged; with dq_r = dq the ordinary RNEA's I a + v x* (I v);
    without velocities I a."""
    (w, v), (wr, vr), (aw, av) = velocity, reference, acceleration
    if moving and not same:
        half = alg.number(sp.Rational(1, 2))
        xw, xv = _motion_cross(w, v, wr, vr)
        fn, ff = _inertia_times(
            body,
            [sub(a, mul(half, x)) for a, x in zip(aw, xw, strict=True)],
            [sub(a, mul(half, x)) for a, x in zip(av, xv, strict=True)],
        )
        rn, rf = _inertia_times(body, wr, vr)
        hn, hf = _inertia_times(body, w, v)
        an, af = _motion_cross_force(w, v, rn, rf)
        bn, bf = _motion_cross_force(wr, vr, hn, hf)
        return add3(fn, scale3(half, add3(an, bn))), add3(ff, scale3(half, add3(af, bf)))
    fn, ff = _inertia_times(body, aw, av)
    if moving:  # the ordinary RNEA: v x* (I v)
        hn, hf = _inertia_times(body, w, v)
        bn, bf = _motion_cross_force(w, v, hn, hf)
        fn, ff = add3(fn, bn), add3(ff, bf)
    return fn, ff


def passivity_rnea_body(alg: Algebra, dq=None, dq_r=None, ddq_r=None, gravity=True) -> list:
    """`passivity_rnea` in body coordinates: each body's motion and force in its own frame."""
    chain = alg.chain
    n = chain.ndof
    steps = [_Step(alg, i) for i in range(n)]
    bodies = _bodies(alg)
    same = dq_r is dq
    w, v = [0, 0, 0], [0, 0, 0]
    wr, vr = [0, 0, 0], [0, 0, 0]
    aw = [0, 0, 0]
    av = [neg(alg.number(g)) for g in chain.gravity] if gravity else [0, 0, 0]
    forces = []
    for i, step in enumerate(steps):
        r = step.r
        if dq is not None:
            sw, sv = step.motion_subspace(dq[i])
            w, v = add3(step.to_child(w), sw), add3(step.to_child(add3(v, cross(w, r))), sv)
            w, v = alg.settle(w), alg.settle(v)
        if dq_r is not None and not same:
            sw, sv = step.motion_subspace(dq_r[i])
            wr_new = add3(step.to_child(wr), sw)
            vr = add3(step.to_child(add3(vr, cross(wr, r))), sv)
            wr, vr = alg.settle(wr_new), alg.settle(vr)
        elif same:
            wr, vr = w, v
        # a_i = X a_parent + S ddq_r + v_i x (S dq_r): the reference acceleration
        av = step.to_child(add3(av, cross(aw, r)))
        aw = step.to_child(aw)
        if ddq_r is not None:
            sw, sv = step.motion_subspace(ddq_r[i])
            aw, av = add3(aw, sw), add3(av, sv)
        if dq is not None and dq_r is not None:
            sw, sv = step.motion_subspace(dq_r[i])
            cw, cv = _motion_cross(w, v, sw, sv)
            aw, av = add3(aw, cw), add3(av, cv)
        aw, av = alg.settle(aw), alg.settle(av)
        moving = dq is not None and dq_r is not None
        fn, ff = _body_force(alg, bodies[i], (w, v), (wr, vr), (aw, av), moving, same)
        forces.append([alg.settle(fn), alg.settle(ff)])
    tau = [0] * n
    for i in reversed(range(n)):
        fn, ff = forces[i]
        tau[i] = steps[i].project(fn, ff)
        if i > 0:
            pn, pf = steps[i].force_to_parent(fn, ff)
            forces[i - 1][0] = alg.settle(add3(forces[i - 1][0], pn))
            forces[i - 1][1] = alg.settle(add3(forces[i - 1][1], pf))
    return alg.settle(tau)


def _inertia_to_parent(alg: Algebra, body: _Body, step: _Step) -> _Body:
    """A (composite) inertia in joint i's frame, expressed about the parent frame's origin."""
    rot = step.rotation_to_parent()
    r = step.r
    hr = mat_vec(rot, body.h)
    # R I_o R^T, computed on the upper triangle only
    ri = [mat_vec(rot, [body.inertia[k][c] for k in range(3)]) for c in range(3)]  # columns of R I
    rir = [[0] * 3 for _ in range(3)]
    for a in range(3):
        for b in range(a, 3):
            rir[a][b] = dot([ri[k][a] for k in range(3)], rot[b])
    rr = dot(r, r)
    rh = dot(r, hr)
    inertia = [[0] * 3 for _ in range(3)]
    for a in range(3):
        for b in range(a, 3):
            shift = sub(mul(body.mass, (rr if a == b else 0)), mul(body.mass, mul(r[a], r[b])))
            cross_term = sub(mul(2, rh) if a == b else 0, add(mul(r[a], hr[b]), mul(hr[a], r[b])))
            inertia[a][b] = inertia[b][a] = add(add(rir[a][b], shift), cross_term)
    flat = alg.settle([inertia[a][b] for a in range(3) for b in range(3)])
    inertia = [flat[3 * a : 3 * a + 3] for a in range(3)]
    h = alg.settle(add3(hr, scale3(body.mass, r)))
    return _Body(mass=body.mass, h=h, inertia=inertia)


def _add_bodies(a: _Body, b: _Body) -> _Body:
    return _Body(
        mass=add(a.mass, b.mass),
        h=add3(a.h, b.h),
        inertia=[add3(ra, rb) for ra, rb in zip(a.inertia, b.inertia, strict=True)],
    )


def crba(alg: Algebra, frames: Frames = Frames.BODY) -> list[list]:
    """M(q) by the composite-rigid-body algorithm; symmetric by construction (one object per
    pair (i, j)). `frames` as for `passivity_rnea`. The joints' armature is added to the
    diagonal."""
    mass = crba_world(alg) if frames == Frames.WORLD else crba_body(alg)
    for i, a in enumerate(alg.chain.armature):
        if a != 0:
            mass[i][i] = alg.settle([add(mass[i][i], alg.number(a))])[0]
    return mass


def crba_body(alg: Algebra) -> list[list]:
    """`crba` in body coordinates: composites moved joint by joint towards the base."""
    n = alg.chain.ndof
    steps = [_Step(alg, i) for i in range(n)]
    composite = _bodies(alg)
    for i in reversed(range(1, n)):
        moved = _inertia_to_parent(alg, composite[i], steps[i])
        composite[i - 1] = _add_bodies(composite[i - 1], moved)
    mass = [[0] * n for _ in range(n)]
    for i in range(n):
        sw, sv = steps[i].motion_subspace(1)
        fn, ff = _inertia_times(composite[i], sw, sv)
        fn, ff = alg.settle(fn), alg.settle(ff)
        mass[i][i] = alg.settle([steps[i].project(fn, ff)])[0]
        for j in reversed(range(i)):
            fn, ff = steps[j + 1].force_to_parent(fn, ff)
            fn, ff = alg.settle(fn), alg.settle(ff)
            mass[i][j] = mass[j][i] = alg.settle([steps[j].project(fn, ff)])[0]
    return mass


def parallel_axes(chain: Chain) -> bool:
    """Every frame is turned about the base z axis only (planar arms, SCARA-like chains)."""
    return all(
        j.z_angle is not None and (not j.revolute or tuple(j.axis[:2]) == (0, 0))
        for j in chain.joints
    )


@dataclass
class _WorldFrame:
    rotation: list  # 3x3: base <- frame of joint i (after its motion)
    origin: list  # the frame's origin in base coordinates
    column: list  # the joint's motion vector (w, v) in base coordinates, at the base origin


def _world_frames(alg: Algebra) -> list[_WorldFrame]:
    """Each joint's frame in base coordinates. With parallel axes every frame is Rz(theta_i),
    theta_i a sum of angles, so its rotation comes from one cos/sin pair, with no products."""
    steps = [_Step(alg, i) for i in range(alg.chain.ndof)]
    parallel = parallel_axes(alg.chain)
    rotation = [[1 if r == c else 0 for c in range(3)] for r in range(3)]
    origin = [0, 0, 0]
    angle = None
    out = []
    for i, (joint, step) in enumerate(zip(alg.chain.joints, steps, strict=True)):
        placed_origin = add3(origin, mat_vec(rotation, step.fixed))
        if parallel:
            angle, c, s_ = alg.turn(angle, joint.z_angle, None)
            placed = _z_rotation(c, s_)
            if step.revolute:
                sign = 1 if step.axis[2] == 1 else -1
                angle, c, s_ = alg.turn(angle, None, i, sign)
                rotation = _z_rotation(c, s_)
            else:
                rotation = placed
        else:
            placed = alg.settle_matrix(_mat_mat(rotation, step.rotation))
            rotation = alg.settle_matrix(_rotate_columns(step, placed) if step.revolute else placed)
        axis = alg.settle(mat_vec(placed, step.axis))
        if step.revolute:
            origin = alg.settle(placed_origin)
            column = axis + alg.settle(cross(origin, axis))
        else:
            origin = alg.settle(add3(placed_origin, mat_vec(placed, step.slide)))
            column = [0, 0, 0] + axis
        out.append(_WorldFrame(rotation, origin, column))
    return out


def _z_rotation(c, s):
    return [[c, neg(s), 0], [s, c, 0], [0, 0, 1]]


def _axpy6(x: list, column: list, rate) -> list:
    return [add(a, mul(b, rate)) for a, b in zip(x, column, strict=True)]


def passivity_rnea_world(alg: Algebra, dq=None, dq_r=None, ddq_r=None, gravity=True) -> list:
    """`passivity_rnea` in base coordinates: every body's motion and force at the base origin,
    so nothing is transformed between bodies (the choice for parallel axes, where the frames
    cost one cos/sin pair each)."""
    frames = _world_frames(alg)
    bodies = _bodies(alg)
    n = alg.chain.ndof
    same = dq_r is dq
    velocity, reference = [0] * 6, [0] * 6
    gravity_ = [neg(alg.number(g)) for g in alg.chain.gravity] if gravity else [0, 0, 0]
    acceleration = [0, 0, 0] + gravity_
    forces = []
    for i, frame in enumerate(frames):
        column = frame.column
        if dq is not None:
            velocity = alg.settle(_axpy6(velocity, column, dq[i]))
        if same:
            reference = velocity
        elif dq_r is not None:
            reference = alg.settle(_axpy6(reference, column, dq_r[i]))
        if ddq_r is not None:
            acceleration = _axpy6(acceleration, column, ddq_r[i])
        if dq is not None and dq_r is not None:
            cw, cv = _motion_cross(velocity[:3], velocity[3:], column[:3], column[3:])
            acceleration = _axpy6(acceleration, cw + cv, dq_r[i])
        acceleration = alg.settle(acceleration)
        body = _world_inertia(alg, bodies[i], frame.rotation, frame.origin)
        w, v = velocity[:3], velocity[3:]
        wr, vr = reference[:3], reference[3:]
        aw, av = acceleration[:3], acceleration[3:]
        moving = dq is not None and dq_r is not None
        fn, ff = _body_force(alg, body, (w, v), (wr, vr), (aw, av), moving, same)
        forces.append(alg.settle(fn + ff))
    tau = [0] * n
    total_force = [0] * 6
    for i in reversed(range(n)):
        total_force = alg.settle([add(a, b) for a, b in zip(total_force, forces[i], strict=True)])
        tau[i] = dot(frames[i].column, total_force)
    return alg.settle(tau)


def crba_world(alg: Algebra) -> list[list]:
    """M(q) by composite inertias in base coordinates: M_ij = J_i . (I_c,max(i,j) J_j)."""
    frames = _world_frames(alg)
    bodies = _bodies(alg)
    n = alg.chain.ndof
    mass = [[0] * n for _ in range(n)]
    composite = None
    for i in reversed(range(n)):
        body = _world_inertia(alg, bodies[i], frames[i].rotation, frames[i].origin)
        composite = body if composite is None else _add_bodies(body, composite)
        column = frames[i].column
        fn, ff = _inertia_times(composite, column[:3], column[3:])
        force = alg.settle(fn + ff)
        for j in range(i + 1):
            mass[i][j] = mass[j][i] = alg.settle([dot(frames[j].column, force)])[0]
    return mass


def coriolis_matrix(alg: Algebra, dq) -> list[list]:
    """C(q, dq), Christoffel-consistent, by composite inertias in the base frame (as Pinocchio's
    computeCoriolisMatrix): C = sum_k J_k^T (I_k dJ_k + B_k J_k) over bodies k.

    In the base frame a joint's motion vector J_j (and its rate dJ_j = v_j x J_j) is the same for
    every body beyond it, so the sums over bodies become composites (I_c,j = sum_{k>=j} I_k and
    B_c,j = sum_{k>=j} B_k, added up tip to base) and each entry of C is a pairing:
    C_ij = J_i . (I_c,j dJ_j + B_c,j J_j) for j >= i, and
    C_ij = (I_c,i J_i) . dJ_j + (J_i^T B_c,i) J_j for j < i.
    B_k is the 6x6 matrix of the body factorisation
    B(v) x = 1/2 [v x* (I x) - I (v x x) + x x* (I v)].
    """
    n = alg.chain.ndof
    frames = _world_frames(alg)
    bodies = _bodies(alg)
    velocity = [0] * 6
    columns, rates, inertias, factors = [], [], [], []
    half = alg.number(sp.Rational(1, 2))
    for i, frame in enumerate(frames):
        column = frame.column
        velocity = alg.settle(_axpy6(velocity, column, dq[i]))
        w, v = velocity[:3], velocity[3:]
        rw, rv = _motion_cross(w, v, column[:3], column[3:])
        columns.append(column)
        rates.append(alg.settle(rw + rv))
        body = _world_inertia(alg, bodies[i], frame.rotation, frame.origin)
        inertias.append(body)
        hn, hf = _inertia_times(body, w, v)
        factor = []
        for k in range(6):
            unit_w = [1 if k == c else 0 for c in range(3)]
            unit_v = [1 if k == 3 + c else 0 for c in range(3)]
            yn, yf = _inertia_times(body, unit_w, unit_v)
            an, af = _motion_cross_force(w, v, yn, yf)
            xw, xv = _motion_cross(w, v, unit_w, unit_v)
            bn, bf = _inertia_times(body, xw, xv)
            cn, cf = _motion_cross_force(unit_w, unit_v, hn, hf)
            entry = [sub(add(a, c), b) for a, b, c in zip(an + af, bn + bf, cn + cf, strict=True)]
            factor.append(alg.settle(scale3(half, entry[:3]) + scale3(half, entry[3:])))
        factors.append(factor)
    coriolis = [[0] * n for _ in range(n)]
    composite, composite_factor = None, None
    forces = [None] * n
    for i in reversed(range(n)):
        composite = inertias[i] if composite is None else _add_bodies(inertias[i], composite)
        composite_factor = (
            factors[i]
            if composite_factor is None
            else [
                alg.settle(add3(a[:3], b[:3]) + add3(a[3:], b[3:]))
                for a, b in zip(factors[i], composite_factor, strict=True)
            ]
        )
        column, rate = columns[i], rates[i]
        fn, ff = _inertia_times(composite, rate[:3], rate[3:])
        applied = _apply_columns(composite_factor, column)
        forces[i] = alg.settle(add3(fn, applied[:3]) + add3(ff, applied[3:]))
        for j in range(i, n):
            coriolis[i][j] = dot(column, forces[j])
        an, af = _inertia_times(composite, column[:3], column[3:])
        momentum = alg.settle(an + af)
        row = [dot(column, b) for b in composite_factor]
        for j in range(i):
            coriolis[i][j] = add(dot(momentum, rates[j]), dot(row, columns[j]))
    return [alg.settle(row) for row in coriolis]


def _mat_mat(a, b):
    return [[dot(a[r], [b[k][c] for k in range(3)]) for c in range(3)] for r in range(3)]


def _rotate_columns(step: _Step, rotation):
    """rotation . R_joint(q): the joint's motion applied to the axes of a frame."""
    columns = [[rotation[r][c] for r in range(3)] for c in range(3)]
    joint = [step._joint_rotate([1 if k == c else 0 for k in range(3)], False) for c in range(3)]
    out = [[0] * 3 for _ in range(3)]
    for c in range(3):
        # column c of rotation . R_j = rotation . (column c of R_j)
        image = [total(mul(columns[k][r], joint[c][k]) for k in range(3)) for r in range(3)]
        for r in range(3):
            out[r][c] = image[r]
    return out


def _world_inertia(alg: Algebra, body: _Body, rotation, origin) -> _Body:
    """A body inertia about its frame origin, expressed about the base origin in base axes."""
    step = _Frame(rotation, origin)
    return _inertia_to_parent(alg, body, step)


class _Frame:
    """A fixed frame (rotation, origin) in base coordinates, with `_Step`'s transform methods."""

    def __init__(self, rotation, origin):
        self._rotation, self.r = rotation, origin

    def rotation_to_parent(self):
        return self._rotation


def _apply_columns(columns, x):
    """sum_k columns[k] x_k: a 6x6 matrix (given by its columns) times a 6-vector."""
    out = [0] * 6
    for column, xk in zip(columns, x, strict=True):
        if _exact(xk, 0):
            continue
        out = [add(a, mul(b, xk)) for a, b in zip(out, column, strict=True)]
    return out


def gravity(alg: Algebra, frames: Frames = Frames.BODY) -> list:
    """G(q): the joint torques that hold the chain at rest against gravity."""
    return passivity_rnea(alg, gravity=True, frames=frames)


def ldl_solve(m: list[list], b: list, divide=None) -> list:
    """x with m x = b for symmetric positive definite m, by m = L D L^T (lower triangle read).

    `divide(a, d)` divides by a pivot (default a / d): the emitted kernels pass one that
    keeps a structurally zero pivot (M singular for every q) from folding into a constant."""
    divide = divide or (lambda a, d: a / d)
    n = len(b)
    lower = [[0] * n for _ in range(n)]
    ld = [[0] * n for _ in range(n)]  # L[j][k] * D[k], reused by every row below j
    d = [0] * n
    for j in range(n):
        dj = m[j][j]
        for k in range(j):
            ld[j][k] = mul(lower[j][k], d[k])
            dj = sub(dj, mul(lower[j][k], ld[j][k]))
        d[j] = dj
        for i in range(j + 1, n):
            lij = m[i][j]
            for k in range(j):
                lij = sub(lij, mul(lower[i][k], ld[j][k]))
            lower[i][j] = 0 if _exact(lij, 0) else divide(lij, dj)
    y = list(b)
    for i in range(n):
        for k in range(i):
            y[i] = sub(y[i], mul(lower[i][k], y[k]))
    x = [divide(y[i], d[i]) for i in range(n)]
    for i in reversed(range(n)):
        for k in range(i + 1, n):
            x[i] = sub(x[i], mul(lower[k][i], x[k]))
    return x
