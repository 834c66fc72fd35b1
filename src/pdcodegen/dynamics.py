"""Manipulator dynamics M(q), C(q, dq), G(q) of eq. (1), derived from first principles.

M comes from the kinetic energy, C from the Christoffel symbols exactly as eq. (2)-(3), and G as
the gradient of the potential energy. All entries are exact polynomials in s_i, c_i (see
`trigpoly`); `Dynamics.in_q` turns any of them into sin/cos of q.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .kinematics import LinkKinematics, forward_kinematics, substituted_links
from .spec import RobotSpec
from .trigpoly import TrigVariables


@dataclass(frozen=True)
class Dynamics:
    """The derivation result: the one input of the proof and emit stages."""

    spec: RobotSpec
    symbolic: bool  # parameters kept as symbols (True) or their values put in (False)
    variables: TrigVariables
    links: tuple[LinkKinematics, ...]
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

    @property
    def parameter_symbols(self) -> tuple[sp.Symbol, ...]:
        """Symbols other than q, dq, s_i, c_i that remain in the expressions."""
        tv = self.variables
        own = set(tv.q) | set(tv.dq) | {s for _, s, _ in tv.trig_pairs} | {c for _, _, c in tv.trig_pairs}
        found = set()
        for m in (self.mass_matrix, self.coriolis_matrix, self.gravity_vector):
            found |= m.free_symbols
        return tuple(sorted(found - own, key=str))

    def in_q(self, expr):
        """An expression of this object written with sin(q_i), cos(q_i)."""
        return self.variables.to_q(expr)


def mass_matrix(links: tuple[LinkKinematics, ...], masses, tv: TrigVariables) -> sp.Matrix:
    """M(q) = sum_i m_i Jv_i^T Jv_i + Jw_i^T I_i Jw_i, from the kinetic energy."""
    n = tv.n
    m = sp.zeros(n, n)
    for link, mass in zip(links, masses, strict=True):
        jv, jw = link.com_jacobian, link.angular_jacobian
        m += mass * (jv.T * jv) + jw.T * link.inertia_world * jw
    upper = {(i, j): tv.normal_form(m[i, j]) for i in range(n) for j in range(i, n)}
    return sp.Matrix(n, n, lambda i, j: upper[(min(i, j), max(i, j))])


def christoffel_symbols(mass: sp.Matrix, tv: TrigVariables) -> tuple:
    """c_ijk = 1/2 (d m_kj/d q_i + d m_ki/d q_j - d m_ij/d q_k), eq. (3)."""
    n = tv.n
    dm = [mass.applyfunc(lambda e, k=k: tv.diff(e, k)) for k in range(n)]  # dm[k] = dM/dq_k
    return tuple(
        tuple(
            tuple(tv.normal_form(sp.Rational(1, 2) * (dm[i][k, j] + dm[j][k, i] - dm[k][i, j]))
                  for k in range(n))
            for j in range(n)
        )
        for i in range(n)
    )


def coriolis_matrix(christoffel: tuple, tv: TrigVariables) -> sp.Matrix:
    """c_kj = sum_i c_ijk dq_i, eq. (2)."""
    n = tv.n
    return sp.Matrix(n, n, lambda k, j: sp.expand(
        sum((christoffel[i][j][k] * tv.dq[i] for i in range(n)), sp.Integer(0))))


def potential_energy(links: tuple[LinkKinematics, ...], masses, gravity) -> sp.Expr:
    """P = -sum_i m_i g . p_ci, with g the gravity acceleration vector in the base frame."""
    g = sp.Matrix(gravity)
    return sp.expand(-sum((mass * (g.T * link.com_position)[0, 0]
                           for link, mass in zip(links, masses, strict=True)), sp.Integer(0)))


def derive(spec: RobotSpec, symbolic: bool = False) -> Dynamics:
    """Derive M, C, G of the spec's robot; `symbolic` keeps named parameters as symbols."""
    links_spec = substituted_links(spec, symbolic)
    gravity = spec.gravity if symbolic else tuple(g.xreplace(spec.numeric_parameters) for g in spec.gravity)
    tv = TrigVariables.for_joints(tuple(link.joint for link in links_spec))
    links = forward_kinematics(links_spec, spec.kinematics, tv)
    masses = [link.mass for link in links_spec]
    mass = mass_matrix(links, masses, tv)
    christoffel = christoffel_symbols(mass, tv)
    coriolis = coriolis_matrix(christoffel, tv)
    potential = tv.normal_form(potential_energy(links, masses, gravity))
    gravity_vector = sp.Matrix([tv.normal_form(tv.diff(potential, i)) for i in range(tv.n)])
    dq = sp.Matrix(tv.dq)
    kinetic = sp.expand(sp.Rational(1, 2) * (dq.T * mass * dq)[0, 0])
    return Dynamics(
        spec=spec,
        symbolic=symbolic,
        variables=tv,
        links=links,
        mass_matrix=mass,
        christoffel_symbols=christoffel,
        coriolis_matrix=coriolis,
        gravity_vector=gravity_vector,
        kinetic_energy=kinetic,
        potential_energy=potential,
    )
