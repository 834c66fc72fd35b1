"""Manipulator dynamics M(q), C(q, dq), G(q) of eq. (1), derived from first principles.

M comes from the kinetic energy (of the links, and of the rotors as the joints' armature on the
diagonal), C from the Christoffel symbols exactly as eq. (2)-(3), and G as the gradient of the
potential energy. Friction is not part of M, C, G: the plant adds F(dq) (`Chain.joints`).
All entries are exact polynomials in s_i, c_i (see `trigpoly`); `Dynamics.in_q` turns any of
them into sin/cos of q.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp
from sympy.polys.rings import PolyElement

from ..spec import RobotSpec
from .chain import Chain, build_chain
from .kinematics import (
    LinkKinematics,
    chain_inputs,
    forward_kinematics_in_ring,
    part_masses,
    variables_of,
)
from .trigpoly import TrigRing, TrigVariables


@dataclass(frozen=True)
class Dynamics:
    """The derivation result: the one input of the proof and emit stages."""

    spec: RobotSpec
    symbolic: bool  # parameters kept as symbols (True) or their values put in (False)
    chain: Chain
    variables: TrigVariables
    links: tuple[LinkKinematics, ...]  # one per rigid part (`Body.parts`), base to tip
    mass_matrix: sp.Matrix
    christoffel_symbols: tuple  # c[i][j][k] of eq. (3), as nested tuples
    coriolis_matrix: sp.Matrix
    gravity_vector: sp.Matrix
    kinetic_energy: sp.Expr
    potential_energy: sp.Expr

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def ndof(self) -> int:
        return self.variables.n

    @property
    def q(self) -> tuple[sp.Symbol, ...]:
        return self.variables.q

    @property
    def dq(self) -> tuple[sp.Symbol, ...]:
        return self.variables.dq

    def total_terms(self) -> int:
        """Terms of M, C and G in all (each entry is an expanded sum): the closed form's size."""
        entries = [*self.mass_matrix, *self.coriolis_matrix, *self.gravity_vector]
        return sum(len(sp.Add.make_args(e)) for e in entries)

    def in_q(self, expr):
        """An expression of this object written with sin(q_i), cos(q_i)."""
        return self.variables.to_q(expr)


def _expr_matrix(tr: TrigRing, rows: list) -> sp.Matrix:
    return sp.Matrix([[tr.expr(p) for p in row] for row in rows])


def _nested_expr(tr: TrigRing, c: list) -> tuple:
    return tuple(tuple(tuple(tr.expr(p) for p in row) for row in plane) for plane in c)


def _mass_matrix(bodies: list, tr: TrigRing) -> list:
    """M(q) = sum_i m_i Jv_i^T Jv_i + Jw_i^T I_i Jw_i, from the kinetic energy; bodies: (mass,
    Jv, Jw, inertia in the base frame) per rigid part, as ring elements."""
    n = tr.variables.n
    upper = {}
    for i in range(n):
        for j in range(i, n):
            total = tr.zero
            for mass, jv, jw, inertia in bodies:
                for r in range(3):
                    total += tr.product(mass, tr.product(jv[r][i], jv[r][j]))
                    for c in range(3):
                        total += tr.product(tr.product(jw[r][i], inertia[r][c]), jw[c][j])
                total = tr.reduce(total)
            upper[i, j] = total
    return [[upper[min(i, j), max(i, j)] for j in range(n)] for i in range(n)]


def _christoffel_symbols(mass: list, tr: TrigRing) -> list:
    """c_ijk = 1/2 (d m_kj/d q_i + d m_ki/d q_j - d m_ij/d q_k), eq. (3)."""
    n = tr.variables.n
    dm = [[[tr.diff(mass[i][j], k) for j in range(n)] for i in range(n)] for k in range(n)]
    half = tr.element(sp.Rational(1, 2))
    return [
        [
            [tr.reduce(half * (dm[i][k][j] + dm[j][k][i] - dm[k][i][j])) for k in range(n)]
            for j in range(n)
        ]
        for i in range(n)
    ]


def _coriolis_matrix(christoffel: list, tr: TrigRing) -> list:
    """c_kj = sum_i c_ijk dq_i, eq. (2)."""
    tv = tr.variables
    dq = [tr.gen(v) for v in tv.dq]
    n = tv.n
    return [
        [sum((christoffel[i][j][k] * dq[i] for i in range(n)), tr.zero) for j in range(n)]
        for k in range(n)
    ]


def _potential_energy(bodies: list, gravity: list, tr: TrigRing) -> PolyElement:
    """P = -sum_i m_i g . p_ci, g the gravity acceleration in the base frame; bodies: (mass,
    COM position) per rigid part, as ring elements; not reduced."""
    total = tr.zero
    for mass, com in bodies:
        total -= mass * sum((g * p for g, p in zip(gravity, com, strict=True)), tr.zero)
    return total


def derive(spec: RobotSpec, symbolic: bool = False) -> Dynamics:
    """Derive M, C, G of the spec's robot; `symbolic` keeps named parameters as symbols."""
    return closed_form(spec, build_chain(spec, symbolic), symbolic)


def closed_form(spec: RobotSpec, chain: Chain, symbolic: bool = False) -> Dynamics:
    """M from the kinetic energy, C from its Christoffel symbols, G from the potential energy.

    Exact, on `TrigRing` elements; within a `trigpoly.term_budget` it raises
    `SizeBudgetExceeded` rather than outgrow the budget.
    """
    tv = variables_of(chain)
    tr = TrigRing(tv, chain_inputs(chain))
    ring_links = forward_kinematics_in_ring(chain, tr)
    masses = [tr.element(mass) for mass in part_masses(chain)]
    bodies = [
        (mass, link.com_jacobian, link.angular_jacobian, link.inertia_world)
        for link, mass in zip(ring_links, masses, strict=True)
    ]
    mass = _mass_matrix(bodies, tr)
    for i, armature in enumerate(chain.armature):  # constant: no Christoffel symbol changes
        if armature != 0:
            mass[i][i] = tr.reduce(mass[i][i] + tr.element(armature))
    christoffel = _christoffel_symbols(mass, tr)
    potential = tr.reduce(
        _potential_energy(
            [(m, link.com_position) for link, m in zip(ring_links, masses, strict=True)],
            [tr.element(g) for g in chain.gravity],
            tr,
        )
    )
    dq = [tr.gen(v) for v in tv.dq]
    kinetic = tr.element(sp.Rational(1, 2)) * sum(
        (dq[i] * mass[i][j] * dq[j] for i in range(tv.n) for j in range(tv.n)), tr.zero
    )
    return Dynamics(
        spec=spec,
        symbolic=symbolic,
        chain=chain,
        variables=tv,
        links=tuple(link.to_expr(tr) for link in ring_links),
        mass_matrix=_expr_matrix(tr, mass),
        christoffel_symbols=_nested_expr(tr, christoffel),
        coriolis_matrix=_expr_matrix(tr, _coriolis_matrix(christoffel, tr)),
        gravity_vector=sp.Matrix([tr.expr(tr.diff(potential, i)) for i in range(tv.n)]),
        kinetic_energy=tr.expr(kinetic),
        potential_energy=tr.expr(potential),
    )
