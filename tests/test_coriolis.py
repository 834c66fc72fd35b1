"""model/coriolis.py: the composite-rate Coriolis matrix against `recursive.coriolis_matrix` (in
floats and exactly on trig polynomials), against the skew identity dM/dt = C + C^T by finite
differences of the CRBA, and its operation count against today's, on seeded random chains."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from random_arms import random_dh_arm, random_planar_arm

from pdcodegen.model import build_model, recursive
from pdcodegen.model.algebras import RingAlgebra, SXAlgebra
from pdcodegen.model.coriolis import coriolis_matrix_composite
from pdcodegen.model.kinematics import chain_inputs, variables_of
from pdcodegen.model.trigpoly import TrigRing
from pdcodegen.spec import parse_spec

PAYLOAD = (
    "payload: {mass: 0.9, com: [0.03, -0.02, 0.06], "
    "inertia: {xx: 0.004, yy: 0.003, zz: 0.002, xy: 0.0003, xz: -0.0001, yz: 0.0002}}\n"
)


def _chain(kind: str, seed: int, n: int):
    if kind == "planar":
        text = random_planar_arm(seed, n)
    else:
        text = random_dh_arm(seed, n)
        if kind == "mdh":
            text = text.replace("kinematics: dh", "kinematics: mdh")
        elif kind == "payload":
            text += PAYLOAD
    return build_model(parse_spec(text, f"{kind}_{seed}.yaml")).chain


CASES = [("dh", 7, 7), ("dh", 16, 7), ("mdh", 5, 7), ("payload", 11, 6), ("planar", 3, 5),
         ("dh", 2, 1), ("dh", 4, 2)]  # fmt: skip


@pytest.mark.parametrize(("kind", "seed", "n"), CASES)
def test_same_matrix_as_the_recursion_in_floats(kind, seed, n):
    chain = _chain(kind, seed, n)
    rng = np.random.default_rng(seed)
    for _ in range(4):
        q, dq = rng.uniform(-3, 3, (2, n))
        theirs = np.array(recursive.coriolis_matrix(recursive.FloatAlgebra(chain, q), list(dq)))
        ours = np.array(coriolis_matrix_composite(recursive.FloatAlgebra(chain, q), list(dq)))
        assert ours.shape == (n, n)
        scale = max(np.max(np.abs(theirs)), 1e-12)
        assert np.max(np.abs(ours - theirs)) <= 1e-12 * scale, (kind, seed)


@pytest.mark.parametrize(("kind", "seed", "n"), [("dh", 7, 7), ("mdh", 5, 6), ("planar", 3, 4)])
def test_skew_identity_by_finite_differences(kind, seed, n):
    """dM/dt = C + C^T along dq (the property the PD+ proofs rest on), with M from the CRBA
    alone: a check that does not go through `recursive.coriolis_matrix`."""
    chain = _chain(kind, seed, n)
    rng = np.random.default_rng(seed + 100)
    h = 1e-6
    for _ in range(5):
        q, dq = rng.uniform(-3, 3, (2, n))
        plus = np.array(recursive.crba(recursive.FloatAlgebra(chain, q + h * dq)), dtype=float)
        minus = np.array(recursive.crba(recursive.FloatAlgebra(chain, q - h * dq)), dtype=float)
        dm = (plus - minus) / (2 * h)
        c = np.array(coriolis_matrix_composite(recursive.FloatAlgebra(chain, q), list(dq)))
        assert np.allclose(c + c.T, dm, rtol=1e-6, atol=1e-6 * np.max(np.abs(dm)))


@pytest.mark.parametrize(("seed", "n"), [(22, 3)])
def test_same_matrix_exactly_on_trig_polynomials(seed, n):
    """On `RingAlgebra` (the proofs' exact algebra, q and dq symbolic) both give the same
    polynomials, term for term."""
    chain = _chain("dh", seed, n)
    tv = variables_of(chain)
    tr = TrigRing(tv, list(chain_inputs(chain)))
    alg = RingAlgebra(chain, tr)
    dq = [tr.gen(x) for x in tv.dq]
    ours = coriolis_matrix_composite(alg, dq)
    theirs = recursive.coriolis_matrix(alg, dq)
    for i in range(n):
        for j in range(n):
            assert tr.reduce(ours[i][j] - theirs[i][j]) == 0, (i, j)


def _instructions(function, chain) -> int:
    n = chain.ndof
    q, dq = ca.SX.sym("q", n), ca.SX.sym("dq", n)
    rows = function(SXAlgebra(chain, q), [dq[i] for i in range(n)])
    out = ca.vertcat(*[ca.horzcat(*row) for row in rows])
    return ca.Function("c", [q, dq], [out]).n_instructions()


@pytest.mark.parametrize(("kind", "seed", "n"), [("dh", 7, 7), ("mdh", 5, 7), ("dh", 6, 6)])
def test_fewer_operations_than_the_recursion(kind, seed, n):
    """The point of the module: at 6-7 joints at least a fifth fewer CasADi instructions."""
    chain = _chain(kind, seed, n)
    ours = _instructions(coriolis_matrix_composite, chain)
    theirs = _instructions(recursive.coriolis_matrix, chain)
    assert ours <= 0.8 * theirs, (ours, theirs)
