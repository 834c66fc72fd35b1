"""The derivation's output form: `derive` computes on sparse polynomials (`TrigRing`) for speed,
and must give exactly what the textbook formulas give on SymPy expressions, in normal form."""

from __future__ import annotations

import pytest
import sympy as sp

from pdcodegen.model.closed_form import derive
from pdcodegen.spec import parse_spec

# small on purpose: the reference formulas below run on plain SymPy expressions
SPATIAL_RPR = """
name: spatial_rpr
kinematics: dh
gravity: [0, 0, -g]
parameters: {g: 9.81, m1: null, tw: null}
links:
  - {joint: revolute, a: 0.1, alpha: tw, d: 0.4, mass: m1, com: [0, -0.1, 0.02],
     inertia: {xx: "m1/12", yy: 0.04, zz: 0.03, xy: 0.002}}
  - {joint: prismatic, a: 0.05, alpha: -90 deg, d: 0.2, theta: 30 deg, mass: 1.5,
     com: [0.01, 0.02, -0.15], inertia: {xx: 0.02, yy: 0.02, zz: 0.004}}
  - {joint: revolute, a: 0.2, alpha: 45 deg, d: 0, mass: 0.8, com: [0.1, 0, 0.01],
     inertia: {xx: 0.003, yy: 0.004, zz: 0.002}}
"""


@pytest.fixture(scope="module", params=["twolink", "twolink-symbolic", "spatial_rpr"])
def dyn(request, derived):
    if request.param == "spatial_rpr":
        return derive(parse_spec(SPATIAL_RPR, "spatial_rpr.yaml"), symbolic=True)
    return derived("twolink", symbolic=request.param.endswith("symbolic"))


def test_outputs_are_in_normal_form(dyn):
    tv = dyn.variables
    for m in (dyn.mass_matrix, dyn.gravity_vector, dyn.coriolis_matrix):
        assert tv.normal_form(m) == m
    assert tv.normal_form(dyn.potential_energy) == dyn.potential_energy
    for link in dyn.links:
        assert tv.normal_form(link.frame) == link.frame


def test_mass_matrix_is_the_kinetic_energy_formula(dyn):
    tv = dyn.variables
    masses = [body.mass for body in dyn.chain.bodies]
    reference = sp.zeros(tv.n, tv.n)
    for link, mass in zip(dyn.links, masses, strict=True):
        jv, jw = link.com_jacobian, link.angular_jacobian
        reference += mass * (jv.T * jv) + jw.T * link.inertia_world * jw
    assert dyn.mass_matrix == tv.normal_form(reference)
    assert dyn.kinetic_energy == sp.expand(
        (sp.Matrix(dyn.dq).T * dyn.mass_matrix * sp.Matrix(dyn.dq))[0, 0] / 2
    )


def test_christoffel_and_coriolis_are_eq2_eq3(dyn):
    tv, m, n = dyn.variables, dyn.mass_matrix, dyn.ndof
    for i in range(n):
        for j in range(n):
            for k in range(n):
                c = (tv.diff(m[k, j], i) + tv.diff(m[k, i], j) - tv.diff(m[i, j], k)) / 2
                assert dyn.christoffel_symbols[i][j][k] == tv.normal_form(c)
    reference = sp.Matrix(
        n,
        n,
        lambda k, j: sp.expand(sum(dyn.christoffel_symbols[i][j][k] * dyn.dq[i] for i in range(n))),
    )
    assert dyn.coriolis_matrix == reference


def test_gravity_is_the_potential_gradient(dyn):
    tv = dyn.variables
    gravity = [
        g.xreplace({} if dyn.symbolic else dyn.spec.numeric_parameters) for g in dyn.spec.gravity
    ]
    masses = [body.mass for body in dyn.chain.bodies]
    potential = -sum(
        m * (sp.Matrix(gravity).T * link.com_position)[0, 0]
        for link, m in zip(dyn.links, masses, strict=True)
    )
    assert dyn.potential_energy == tv.normal_form(potential)
    for i in range(tv.n):
        assert dyn.gravity_vector[i] == tv.normal_form(tv.diff(dyn.potential_energy, i))


def test_float_inputs_stay_floats():
    """Floats in the inputs (a URDF's decimals, callers outside the pipeline) come back out of
    the ring as `normal_form` gives them, through products, reductions and derivatives."""
    from pdcodegen.model.trigpoly import TrigRing, TrigVariables

    tv = TrigVariables.for_joints(("revolute", "prismatic"))
    s1, q2 = tv.s(0), tv.q[1]
    m = sp.Matrix(
        [
            [sp.Float("0.1") * q2**2 + sp.sqrt(2) * s1**3, sp.Float("0.3") * tv.c(0)],
            [sp.Float("0.3") * tv.c(0), 1],
        ]
    )
    tr = TrigRing(tv, list(m))
    half = tr.element(sp.Rational(1, 2))
    got, reference = [], []
    for i in range(2):
        for j in range(2):
            for k in range(2):
                ring = half * (
                    tr.diff(tr.element(m[k, j]), i)
                    + tr.diff(tr.element(m[k, i]), j)
                    - tr.diff(tr.element(m[i, j]), k)
                )
                got.append(tr.expr(tr.reduce(ring)))
                reference.append(
                    tv.normal_form(
                        (tv.diff(m[k, j], i) + tv.diff(m[k, i], j) - tv.diff(m[i, j], k)) / 2
                    )
                )
    assert got == reference
    assert any(e.has(sp.Float) for e in got)
    square = tr.product(tr.element(m[0, 0]), tr.element(m[0, 0]))
    assert tr.expr(square) == tv.normal_form(sp.expand(m[0, 0] ** 2))


def test_a_symbol_in_a_denominator_is_a_coefficient_with_one_normal_form():
    """mp / (m3 + mp) and its relatives (a combined centre of mass with a run-time payload):
    equal expressions reduce to one element, so exact identities hold (issue 21, item 4)."""
    from pdcodegen.model.trigpoly import TrigRing, TrigVariables

    tv = TrigVariables.for_joints(("revolute",))
    m3, mp = sp.symbols("m3 mp", real=True)
    s, c = tv.s(0), tv.c(0)
    inputs = [m3 * s / (m3 + mp), mp * c / (m3 + mp), 1 / (20 * mp + 40)]
    tr = TrigRing(tv, inputs)
    a, b, _ = (tr.element(e) for e in inputs)
    total = tr.product(a, tr.element(s)) + tr.product(b, tr.element(c))
    # m3 s^2 / (m3 + mp) + mp c^2 / (m3 + mp) with s^2 = 1 - c^2
    assert total == tr.element(m3 / (m3 + mp) + (mp - m3) * c**2 / (m3 + mp))
    assert tr.element(sp.expand(4 * c**2 * mp / 25 - 28 * c**2 * mp / (5 * (20 * mp + 40))))
    assert tr.element(mp / (m3 + mp) + m3 / (m3 + mp)) == tr.one


def test_the_work_budget_counts_term_operations_the_same_every_time():
    """Products and reductions are charged their size in terms: the same computation stops at
    the same count, whatever the machine; an inner budget does not spend the outer one."""
    from pdcodegen.model.trigpoly import TrigRing, TrigVariables, WorkBudgetExceeded, work_budget

    tv = TrigVariables.for_joints(("revolute", "revolute", "revolute"))
    tr = TrigRing(tv, [])
    p = sum((tr.element(tv.s(i) + tv.c(i)) for i in range(3)), tr.zero)

    def power():
        x = tr.one
        for _ in range(6):
            x = tr.product(x, p)
        return x

    stops = []
    for _ in range(2):
        with pytest.raises(WorkBudgetExceeded) as over, work_budget(500):
            power()
        stops.append(str(over.value))
    assert stops[0] == stops[1] and "(budget 500)" in stops[0]
    from pdcodegen.model import trigpoly

    with work_budget(10**9):
        expected = power()
        cost = trigpoly._WORK_BUDGET.get()[1]
    with work_budget(cost):  # exactly one power's worth
        with work_budget(cost):
            assert power() == expected
        assert power() == expected  # the inner block spent its own count
        with pytest.raises(WorkBudgetExceeded):
            tr.product(p, p)
