"""The Coriolis matrix C(q, dq) by composites of inertia, inertia rate and momentum (O(n^2)).

The same Christoffel-consistent C as `recursive.coriolis_matrix` (Echeandia and Wensing 2021,
"Numerical methods to compute the Coriolis matrix and Christoffel symbols for rigid-body
systems", the algorithm Pinocchio's computeCoriolisMatrix runs), with a smaller constant: that
one forms each body's 6x6 factor B_k and adds the 36 entries tip to base; here B_k is never
formed. In base coordinates, with I_k the spatial inertia of body k, v_k its velocity and
h_k = I_k v_k its momentum,

    B_k x = 1/2 [v_k x* (I_k x) - I_k (v_k x x) + x x* h_k] = 1/2 [dI_k x + x x* h_k],

where dI_k = v_k x* I_k - I_k v_k x is the rate of I_k: a spatial inertia itself, of zero mass,
first moment dh = w x h + m v_o and rotational part dI_o = P + P^T - h v_o^T - v_o h^T
+ 2 (v_o . h) 1 with P = [w x] I_o ((w, v_o) = v_k at the base origin). Both parts are linear in
the body's data, so the composites over the bodies beyond joint j are 9 numbers (the sum of the
dI_k) and 6 (the sum of the h_k) instead of 36. With J_j the joint's motion vector, dJ_j =
v_j x J_j its rate, Ic_j, dIc_j, Hc_j the composites from body j to the tip:

    f_j = Ic_j dJ_j + 1/2 (dIc_j J_j + J_j x* Hc_j)      C_ij = J_i . f_j        (i <= j)
    g_i = 1/2 (dIc_i J_i - J_i x* Hc_i), m_i = Ic_i J_i   C_ij = m_i . dJ_j + g_i . J_j  (j < i)

(the second because dIc_i is symmetric and x . (y x* f) = -y . (x x* f)).

Cost: a few hundred operations per joint and one or two 6-vector dot products per entry of C,
against `recursive.coriolis_matrix`'s 6x6 factor per body (tests/test_coriolis.py compares the
two on random chains; bench/bench_casadi_peer.py-style counts are in docs/scaling.md).
"""

from __future__ import annotations

import sympy as sp

from .recursive import (
    Algebra,
    _axpy6,
    _bodies,
    _Body,
    _inertia_times,
    _motion_cross,
    _motion_cross_force,
    _world_frames,
    _world_inertia,
    add,
    add3,
    cross,
    dot,
    mul,
    scale3,
    sub,
)


def _rate_of_inertia(alg: Algebra, body: _Body, w, v) -> _Body:
    """dI = v x* I - I v x of a base-frame inertia moving with velocity (w, v): zero mass, first
    moment w x h + m v, rotational part P + P^T - h v^T - v h^T + 2 (v . h) 1, P = [w x] I_o."""
    h, inertia = body.h, body.inertia
    dh = alg.settle(add3(cross(w, h), scale3(body.mass, v)))
    columns = [cross(w, [inertia[r][c] for r in range(3)]) for c in range(3)]  # P's columns
    vh = mul(2, dot(v, h))
    rate = [[0] * 3 for _ in range(3)]
    for a in range(3):
        for b in range(a, 3):
            entry = sub(add(columns[b][a], columns[a][b]), add(mul(h[a], v[b]), mul(v[a], h[b])))
            rate[a][b] = rate[b][a] = add(entry, vh) if a == b else entry
    flat = alg.settle([rate[a][b] for a in range(3) for b in range(3)])
    return _Body(mass=0, h=dh, inertia=[flat[3 * a : 3 * a + 3] for a in range(3)])


def _sum(a: _Body | None, b: _Body) -> _Body:
    if a is None:
        return b
    return _Body(
        mass=add(a.mass, b.mass),
        h=add3(a.h, b.h),
        inertia=[add3(ra, rb) for ra, rb in zip(a.inertia, b.inertia, strict=True)],
    )


def _settled(alg: Algebra, body: _Body) -> _Body:
    flat = alg.settle([body.mass, *body.h, *(x for row in body.inertia for x in row)])
    return _Body(mass=flat[0], h=flat[1:4], inertia=[flat[4 + 3 * a : 7 + 3 * a] for a in range(3)])


def coriolis_matrix_composite(alg: Algebra, dq) -> list[list]:
    """C(q, dq), Christoffel-consistent, by composite inertias, inertia rates and momenta in
    the base frame (the module doc); the same matrix as `recursive.coriolis_matrix`."""
    n = alg.chain.ndof
    frames = _world_frames(alg)
    bodies = _bodies(alg)
    half = alg.number(sp.Rational(1, 2))
    velocity = [0] * 6
    columns, rates, inertias, inertia_rates, momenta = [], [], [], [], []
    for i, frame in enumerate(frames):
        column = frame.column
        velocity = alg.settle(_axpy6(velocity, column, dq[i]))
        w, v = velocity[:3], velocity[3:]
        rw, rv = _motion_cross(w, v, column[:3], column[3:])
        columns.append(column)
        rates.append(alg.settle(rw + rv))
        body = _world_inertia(alg, bodies[i], frame.rotation, frame.origin)
        inertias.append(body)
        inertia_rates.append(_rate_of_inertia(alg, body, w, v))
        hn, hf = _inertia_times(body, w, v)
        momenta.append(alg.settle(hn + hf))
    coriolis = [[0] * n for _ in range(n)]
    composite = composite_rate = None
    momentum = [0] * 6
    forces = [None] * n
    for i in reversed(range(n)):
        composite = _settled(alg, _sum(composite, inertias[i]))
        composite_rate = _settled(alg, _sum(composite_rate, inertia_rates[i]))
        momentum = alg.settle([add(a, b) for a, b in zip(momentum, momenta[i], strict=True)])
        column, rate = columns[i], rates[i]
        dn, df = _inertia_times(composite_rate, column[:3], column[3:])
        xn, xf = _motion_cross_force(column[:3], column[3:], momentum[:3], momentum[3:])
        rn, rf = _inertia_times(composite, rate[:3], rate[3:])
        plus = [mul(half, add(d, x)) for d, x in zip(dn + df, xn + xf, strict=True)]
        minus = alg.settle([mul(half, sub(d, x)) for d, x in zip(dn + df, xn + xf, strict=True)])
        forces[i] = alg.settle([add(r, p) for r, p in zip(rn + rf, plus, strict=True)])
        for j in range(i, n):
            coriolis[i][j] = dot(column, forces[j])
        mn, mf = _inertia_times(composite, column[:3], column[3:])
        moment = alg.settle(mn + mf)
        for j in range(i):
            coriolis[i][j] = add(dot(moment, rates[j]), dot(minus, columns[j]))
    return [alg.settle(row) for row in coriolis]
