"""General lemmas, proven for the number of joints at hand over an ARBITRARY model.

The stability argument needs only two facts about the robot: M(q) is symmetric and C(q, dq) is
built from the Christoffel symbols of M (eq. 2-3). So the identities it rests on are proven here
once per n, for a generic model, never for the robot's own, possibly enormous, M:

- dM/dt - 2C is skew-symmetric, and dM/dt = C + C^T (Property 2, eq. 4);
- the Euler-Lagrange equations of T = 1/2 dq^T M dq and a potential P are M ddq + C dq + G;
- the closed-loop error equation (12) of a PD+ law, for any M, C, G;
- V' = -de^T Kv de along the closed loop, for the law's own gain matrices.

The generic model: at a configuration q, the entries m_ij = m_ji of M, their partial derivatives
dm_ijk = d m_ij / d q_k (symmetric in i, j) and the gradient g_i = dP/dq_i are independent
symbols; every derivative along a motion is the chain rule, d/dt m_ij = sum_k dm_ijk dq_k. An
identity that expands to zero in these symbols holds for every symmetric M(q) and every P(q),
so for every robot. The robot-specific facts (M symmetric, C from the Christoffel symbols of M,
the kernels equal the model) are separate obligations; together they make the lemmas apply to
the generated code. Polynomials in plain symbols expand fast, so a 20-joint arm costs seconds.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp


@dataclass(frozen=True)
class GenericModel:
    """A symmetric M, its partial derivatives and a gradient G, as symbols; C from M."""

    q: tuple[sp.Symbol, ...]
    dq: tuple[sp.Symbol, ...]
    mass: sp.Matrix
    mass_derivatives: tuple  # [k] -> the matrix d M / d q_k
    gravity: sp.Matrix

    @property
    def n(self) -> int:
        return len(self.q)

    def mdot_terms(self, a: int, b: int, scale=1) -> list:
        """dM/dt entry (a, b) = sum_k dm_abk dq_k, as terms."""
        dm = self.mass_derivatives
        return [scale * dm[k][a, b] * self.dq[k] for k in range(self.n)]

    def coriolis_terms(self, k: int, j: int, scale=1) -> list:
        """C entry (k, j) = sum_i c_ijk dq_i, c_ijk = 1/2 (dm_kji + dm_kij - dm_ijk)."""
        dm = self.mass_derivatives
        half = sp.Rational(1, 2) * scale
        out = []
        for i in range(self.n):
            dq = self.dq[i]
            out += [half * dm[i][k, j] * dq, half * dm[j][k, i] * dq, -half * dm[k][i, j] * dq]
        return out


@cache
def generic_model(q: tuple[sp.Symbol, ...], dq: tuple[sp.Symbol, ...]) -> GenericModel:
    """The generic model over the given coordinates (the laws' own q and dq symbols)."""
    n = len(q)
    entries, derivative = {}, {}
    for i in range(n):
        for j in range(i, n):
            entries[i, j] = entries[j, i] = sp.Symbol(f"m_{i + 1}_{j + 1}", real=True)
            for k in range(n):
                symbol = sp.Symbol(f"dm_{i + 1}_{j + 1}_{k + 1}", real=True)
                derivative[i, j, k] = derivative[j, i, k] = symbol
    mass = sp.Matrix(n, n, lambda i, j: entries[i, j])
    derivatives = tuple(sp.Matrix(n, n, lambda i, j, k=k: derivative[i, j, k]) for k in range(n))
    gravity = sp.Matrix([sp.Symbol(f"g_{i + 1}", real=True) for i in range(n)])
    return GenericModel(q, dq, mass, derivatives, gravity)


def is_zero(expr) -> bool:
    if isinstance(expr, sp.MatrixBase):
        return all(is_zero(e) for e in expr)
    return sp.expand(expr) == 0


# Each residual is built as one flat sum of products of symbols (`sp.Add(*terms)`), which
# collects equal products in one pass: no nested sums to expand, so the cost is the number of
# terms, about n^3 for the quadratic identities.


def skew_residual(model: GenericModel) -> sp.Matrix:
    """N + N^T for N = dM/dt - 2C: zero for every symmetric M with its Christoffel C."""
    n = model.n

    def entry(a, b):
        terms = model.mdot_terms(a, b) + model.mdot_terms(b, a)
        terms += model.coriolis_terms(a, b, -2) + model.coriolis_terms(b, a, -2)
        return sp.Add(*terms)

    return sp.Matrix(n, n, entry)


def mass_rate_residual(model: GenericModel) -> sp.Matrix:
    """dM/dt - C - C^T."""

    def entry(a, b):
        terms = model.mdot_terms(a, b)
        terms += model.coriolis_terms(a, b, -1) + model.coriolis_terms(b, a, -1)
        return sp.Add(*terms)

    return sp.Matrix(model.n, model.n, entry)


def friction_symbols(n: int, feedforward: bool) -> tuple[tuple, tuple]:
    """Generic friction: f_i = F_i(dq_i) in the plant, r_i = F_i(dq_d,i) fed forward (or 0)."""
    plant = tuple(sp.Symbol(f"f_{i + 1}", real=True) for i in range(n))
    reference = (
        tuple(sp.Symbol(f"r_{i + 1}", real=True) for i in range(n))
        if feedforward
        else (sp.Integer(0),) * n
    )
    return plant, reference


def closed_loop_residual(
    model: GenericModel, kp: sp.Matrix, kv: sp.Matrix, e, de, ddq_d, friction=None
) -> sp.Matrix:
    """Plant (1) with tau = -Kp e - Kv de + M ddq_d + C dq_d + G, minus the right side of (12).

    M (ddq - ddq_d) with M ddq = tau - C dq - G, against -Kp e - Kv de - C de: holds for any
    M, C, G (here entries c_ij, g_i, m_ij are free symbols), dq_d = dq - de. With `friction`
    (plant f, feed-forward r, from `friction_symbols`): the plant is M ddq + C dq + G + f = tau,
    the law adds r, and the right side gains -(f - r).
    """
    n = model.n
    c = sp.Matrix(n, n, lambda i, j: sp.Symbol(f"c_{i + 1}_{j + 1}", real=True))
    m, g = model.mass, model.gravity
    dq = sp.Matrix(model.dq)
    dq_d = dq - de
    feedback = -kp * e - kv * de
    rows = []
    for i in range(n):
        terms = [feedback[i]]  # tau_i - (C dq)_i - g_i - (M ddq_d)_i, tau as the law gives it
        for j in range(n):
            terms += [m[i, j] * ddq_d[j], c[i, j] * dq_d[j], -c[i, j] * dq[j], -m[i, j] * ddq_d[j]]
        terms += [g[i], -g[i]]
        terms += [-feedback[i]] + [c[i, j] * de[j] for j in range(n)]  # minus the right side
        if friction is not None:
            f, r = friction[0][i], friction[1][i]
            terms += [r, -f]  # the law's r_i; the plant's -f_i
            terms += [f, -r]  # minus the right side's -(f_i - r_i)
        rows.append(sp.Add(*(sp.expand(t) for t in terms)))
    return sp.Matrix(rows)


def lyapunov_residual(
    model: GenericModel, kp: sp.Matrix, kv: sp.Matrix, e, de, friction=None
) -> sp.Expr:
    """V' + de^T Kv de for V = 1/2 de^T M de + sum_i F_i(e_i), F_i' = e_i k_p,i(e_i).

    With `friction` (f, r as in `closed_loop_residual`) the closed loop has -(f - r) more, and
    the residual is V' + de^T Kv de + de^T (f - r).

    V' by the chain rule along the closed loop (12): de^T M de' from (12), 1/2 de^T (dM/dt) de,
    and d/dt F_i(e_i) = e_i k_p,i(e_i) de_i (the integral term; obligation integral-term-*).
    The outer factors de_i are free symbols: the identity then holds for every de, so also for
    de = dq - dq_d, which the gain matrices are written in.
    """
    n = model.n
    rate = sp.symbols(f"de_1:{n + 1}", real=True)
    kp_e = kp * e
    kv_de = kv * de
    terms = []
    for i in range(n):
        terms += [-rate[i] * kp_e[i], -rate[i] * kv_de[i]]  # de^T M de' from (12): de^T (...)
        for j in range(n):
            terms += [rate[i] * rate[j] * t for t in model.coriolis_terms(i, j, -1)]
            terms += [rate[i] * rate[j] * t for t in model.mdot_terms(i, j, sp.Rational(1, 2))]
        terms += [kp_e[i] * rate[i], rate[i] * kv_de[i]]  # the integral term; + de^T Kv de
        if friction is not None:
            f, r = friction[0][i], friction[1][i]
            terms += [-rate[i] * f, rate[i] * r]  # de^T M de' from the loop's -(f - r)
            terms += [rate[i] * f, -rate[i] * r]  # + de^T (f - r)
    return sp.Add(*terms)


def adaptive_symbols(n: int) -> tuple:
    """Generic quantities of the adaptive loop: s (the sliding variable s = de + Lambda e), w
    (the regressor times the parameter error, Y theta~), and the reference motion's q''_r."""
    s = tuple(sp.Symbol(f"s_{i + 1}", real=True) for i in range(n))
    w = tuple(sp.Symbol(f"w_{i + 1}", real=True) for i in range(n))
    ddq_r = tuple(sp.Symbol(f"ddq_r{i + 1}", real=True) for i in range(n))
    return s, w, ddq_r


def adaptive_closed_loop_residual(model: GenericModel, kd: sp.Matrix, friction=None):
    """Plant (1) with tau = Y theta^ - K_D s, minus M s' + C s + K_D s - Y theta~ (Slotine-Li).

    Y theta^ = Y theta + Y theta~ = M ddq_r + C dq_r + G [+ r] + w: the regressor's defining
    identity (obligation kernel-regressor) with w = Y theta~ free. M s' = M ddq - M ddq_r with
    M ddq = tau - C dq - G [- f] and dq_r = dq - s. With `friction` (plant f = F(dq), the
    regressor's r = F(dq_r)) the right side gains -(f - r). Holds for any M, C, G (free
    symbols m_ij, c_ij, g_i)."""
    n = model.n
    c = sp.Matrix(n, n, lambda i, j: sp.Symbol(f"c_{i + 1}_{j + 1}", real=True))
    m, g = model.mass, model.gravity
    s, w, ddq_r = adaptive_symbols(n)
    dq = model.dq
    rows = []
    for i in range(n):
        kd_s = sum(kd[i, j] * s[j] for j in range(n))
        terms = [w[i], -kd_s, g[i], -g[i]]  # tau_i - (C dq)_i - g_i - (M ddq_r)_i
        for j in range(n):
            terms += [m[i, j] * ddq_r[j], c[i, j] * (dq[j] - s[j]), -c[i, j] * dq[j]]
            terms += [-m[i, j] * ddq_r[j]]
        terms += [c[i, j] * s[j] for j in range(n)] + [kd_s, -w[i]]  # minus the right side
        if friction is not None:
            f, r = friction[0][i], friction[1][i]
            terms += [r, -f, f, -r]
        rows.append(sp.Add(*(sp.expand(t) for t in terms)))
    return sp.Matrix(rows)


def adaptive_lyapunov_residual(model: GenericModel, kd: sp.Matrix, friction=None) -> sp.Expr:
    """V' + s^T K_D s [+ s^T (f - r)] for V = 1/2 s^T M s + 1/2 theta~^T Gamma^-1 theta~.

    Along the closed loop M s' = w - K_D s - C s [- (f - r)] (adaptive_closed_loop_residual),
    the update theta^' = -Gamma Y^T s with theta constant and Gamma symmetric positive definite
    gives d/dt 1/2 theta~^T Gamma^-1 theta~ = theta~^T Gamma^-1 theta^' = -(Y theta~)^T s =
    -w^T s; 1/2 s^T (dM/dt) s by the chain rule. What is left, -s^T C s + 1/2 s^T (dM/dt) s,
    vanishes for C built from M's Christoffel symbols."""
    n = model.n
    s, w, _ = adaptive_symbols(n)
    terms = []
    for i in range(n):
        kd_s = sum(kd[i, j] * s[j] for j in range(n))
        terms += [s[i] * w[i], -s[i] * kd_s]  # s^T M s' from the closed loop
        for j in range(n):
            terms += [s[i] * s[j] * t for t in model.coriolis_terms(i, j, -1)]
            terms += [s[i] * s[j] * t for t in model.mdot_terms(i, j, sp.Rational(1, 2))]
        terms += [-w[i] * s[i]]  # the parameter error's part of V'
        terms += [s[i] * kd_s]  # + s^T K_D s
        if friction is not None:
            f, r = friction[0][i], friction[1][i]
            terms += [-s[i] * (f - r), s[i] * (f - r)]
    return sp.expand(sp.Add(*terms))


def euler_lagrange_residual(model: GenericModel) -> sp.Matrix:
    """d/dt dT/d(dq) - dT/dq + dP/dq - (M ddq + C dq + G), T = 1/2 dq^T M dq, G = dP/dq.

    dT/d(dq) = M dq, so d/dt dT/d(dq) = (dM/dt) dq + M ddq (chain rule); dT/dq_k =
    1/2 dq^T (dM/dq_k) dq.
    """
    n = model.n
    dq = model.dq
    ddq = sp.symbols(f"ddq1:{n + 1}", real=True)
    m, g, dm = model.mass, model.gravity, model.mass_derivatives
    rows = []
    for i in range(n):
        terms = [g[i], -g[i]]
        for j in range(n):
            terms += [t * dq[j] for t in model.mdot_terms(i, j)]  # (dM/dt dq)_i
            terms += [m[i, j] * ddq[j], -m[i, j] * ddq[j]]
            terms += [-dq[j] * t for t in model.coriolis_terms(i, j)]  # -(C dq)_i
            for k in range(n):
                terms.append(-sp.Rational(1, 2) * dm[i][j, k] * dq[j] * dq[k])  # -dT/dq_i
        rows.append(sp.Add(*terms))
    return sp.Matrix(rows)


@cache
def ldl_solve_holds(n: int) -> bool | str:
    """The LDL^T solve of `model.recursive.ldl_solve` is exact for every symmetric matrix with
    nonzero pivots, proven through its recurrences (each computed quantity a fresh symbol,
    substituted one level deep, so the proof is linear in the entries for any n):

    d_j = a_jj - sum_{k<j} l_jk^2 d_k and l_ij = (a_ij - sum_{k<j} l_ik l_jk d_k) / d_j give
    L D L^T = A; y_i = b_i - sum_{k<i} l_ik y_k gives L y = b; z_i = y_i / d_i gives D z = y;
    x_i = z_i - sum_{k>i} l_ki x_k gives L^T x = z. So A x = L D L^T x = L D z = L y = b.
    Returns True, or the first identity that fails.
    """
    a = {(i, j): sp.Symbol(f"a_{min(i, j)}_{max(i, j)}") for i in range(n) for j in range(n)}
    low = {(i, j): sp.Symbol(f"l_{i}_{j}") for i in range(n) for j in range(i)}
    d = [sp.Symbol(f"d_{j}") for j in range(n)]
    b, y, z, x = (sp.symbols(f"{c}_0:{n}") for c in "byzx")

    def entry(i, k):  # L, unit lower triangular
        return sp.Integer(1) if i == k else low.get((i, k), sp.Integer(0))

    pivot = {
        j: a[j, j] - sum((low[j, k] ** 2 * d[k] for k in range(j)), sp.Integer(0)) for j in range(n)
    }
    factor = {
        (i, j): (a[i, j] - sum((low[i, k] * low[j, k] * d[k] for k in range(j)), sp.Integer(0)))
        / d[j]
        for (i, j) in low
    }
    for i in range(n):
        for j in range(i + 1):
            ldl = sum((entry(i, k) * d[k] * entry(j, k) for k in range(j + 1)), sp.Integer(0))
            definition = {d[j]: pivot[j]} if i == j else {low[i, j]: factor[i, j]}
            if sp.simplify(ldl.xreplace(definition) - a[i, j]) != 0:
                return f"(L D L^T)_{i + 1}{j + 1} != a_{i + 1}{j + 1}"
    for i in range(n):
        y_def = b[i] - sum((low[i, k] * y[k] for k in range(i)), sp.Integer(0))
        row = sum((entry(i, k) * y[k] for k in range(i + 1)), sp.Integer(0))
        if sp.expand(row.xreplace({y[i]: y_def}) - b[i]) != 0:
            return f"(L y)_{i + 1} != b_{i + 1}"
        if sp.simplify(d[i] * (y[i] / d[i]) - y[i]) != 0:
            return f"(D z)_{i + 1} != y_{i + 1}"
        x_def = z[i] - sum((low[k, i] * x[k] for k in range(i + 1, n)), sp.Integer(0))
        column = sum((entry(k, i) * x[k] for k in range(i, n)), sp.Integer(0))
        if sp.expand(column.xreplace({x[i]: x_def}) - z[i]) != 0:
            return f"(L^T x)_{i + 1} != z_{i + 1}"
    return True
