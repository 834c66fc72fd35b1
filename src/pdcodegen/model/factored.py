"""Kernels printed from the closed form itself, factored: the cheaper choice for small arms.

For an arm whose closed form is small (the paper's arms), evaluating its polynomials can cost
fewer operations than the general recursions. Expanded, they would not: every trig product is
multiplied out once per term. So each coefficient polynomial of the model (an entry of M, a
Christoffel symbol c_ijk of eq. 3, an entry of G) is

- split into its constant and the rest, and the rest normalised by one coefficient, so entries
  that differ only by a constant and a factor (M_11 = a + 2u, M_12 = b + u) share one
  evaluation of u, and every Christoffel symbol that is a multiple of one polynomial (the two-link
  arm's are all +-h) is computed once;
- evaluated in Horner form over the trig variables (`horner_form`, exact coefficients).

Then C(q, dq) dq_d = sum c_ijk dq_i dq_d,j groups its terms by shared polynomial. The factoring
is exact (rational or opaque-constant coefficients; checked against the closed form by
`FactoredModel.residual`); the kernels round each coefficient to the nearest double, as the
recursive ones do.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from ..model import Dynamics


@dataclass
class _Shared:
    """One normalised polynomial times its scale, in Horner form (made once, on first use)."""

    normal: sp.Expr
    generators: tuple
    scale: sp.Expr = sp.Integer(1)
    _horner: sp.Expr | None = None

    @property
    def expr(self) -> sp.Expr:
        if self._horner is None:
            scaled = self.normal if self.scale == 1 else sp.expand(self.scale * self.normal)
            self._horner = horner_form(scaled, self.generators)
        return self._horner


def horner_form(expr: sp.Expr, generators: tuple) -> sp.Expr:
    """`expr` (expanded) in Horner form over `generators`, the first outermost; every other
    symbol stays in the coefficients. The same form as SymPy's `horner`, built from the terms
    directly (SymPy's goes through a Poly per level: minutes for a 3-joint arm's C)."""
    terms: dict[tuple, list] = {}
    index = {g: k for k, g in enumerate(generators)}
    for term in sp.Add.make_args(sp.expand(expr)):
        exponents = [0] * len(generators)
        rest = []
        for factor in sp.Mul.make_args(term):
            base, power = factor.as_base_exp()
            if base in index and power.is_Integer and power > 0:
                exponents[index[base]] += int(power)
            else:
                rest.append(factor)
        terms.setdefault(tuple(exponents), []).append(sp.Mul(*rest))
    return _horner({m: sp.Add(*c) for m, c in terms.items()}, generators, 0)


def _horner(terms: dict, generators: tuple, k: int) -> sp.Expr:
    if k == len(generators):
        return sp.Add(*terms.values())
    x = generators[k]
    groups: dict[int, dict] = {}
    for monomial, coefficient in terms.items():
        groups.setdefault(monomial[k], {})[monomial] = coefficient
    powers = sorted(groups, reverse=True)
    result = sp.Integer(0)
    for e, below in zip(powers, [*powers[1:], 0], strict=True):
        result = result + _horner(groups[e], generators, k + 1)
        result = result * x ** (e - below) if e != below else result
    return result


@dataclass
class FactoredModel:
    """Every coefficient polynomial of M, c_ijk and G as constant + factor * shared."""

    dyn: Dynamics
    generators: tuple[sp.Symbol, ...]
    shared: dict = field(default_factory=dict)  # normalised polynomial -> _Shared
    pieces: dict = field(default_factory=dict)  # expr -> (constant, factor, key or None)
    gravity_chain: list = field(default_factory=list)  # (base or None, expr) per G_k
    # Horner form over the joints' variables only: the opaque constants stay in the
    # coefficients, which fold to numbers when translated (and Horner over 16 variables is slow)
    horner_generators: tuple = ()

    def piece(self, expr: sp.Expr):
        """(constant, factor, shared key) with expr = constant + factor * shared[key]."""
        expr = sp.expand(expr)
        if expr in self.pieces:
            return self.pieces[expr]
        if expr == 0 or not (expr.free_symbols & set(self.generators)):
            result = (expr, sp.Integer(0), None)
        else:
            poly = sp.Poly(expr, *self.generators)
            constant = poly.coeff_monomial(1)
            rest = poly - constant
            lead = rest.terms()[0][1]  # the first coefficient in SymPy's term order
            normal = sp.expand((rest / lead).as_expr())
            if normal not in self.shared:
                self.shared[normal] = _Shared(normal, self.horner_generators)
            result = (sp.sympify(constant), sp.sympify(lead), normal)
        self.pieces[expr] = result
        return result

    def rescale(self) -> None:
        """Scale each shared polynomial by the factor most of its uses have, so that they
        read it with factor 1 (one multiplication fewer each)."""
        uses: dict = {}
        for _, factor, key in self.pieces.values():
            if key is not None:
                uses.setdefault(key, []).append(factor)
        users: dict = {}
        for expr, (_, _, key) in self.pieces.items():
            if key is not None:
                users.setdefault(key, []).append(expr)
        for key, factors in uses.items():
            scale = max(set(factors), key=lambda f: (factors.count(f), -factors.index(f)))
            if scale == 1:
                continue
            self.shared[key].scale = scale
            for expr in users[key]:
                constant, factor, _ = self.pieces[expr]
                self.pieces[expr] = (constant, factor / scale, key)

    def residual(self, expr: sp.Expr) -> sp.Expr:
        """expr minus its factored form, expanded: zero when the factoring is exact."""
        constant, factor, key = self.piece(expr)
        shared = self.shared[key].expr if key is not None else 0
        return sp.expand(expr - constant - factor * shared)


def _is_zero(x) -> bool:
    return isinstance(x, int) and x == 0


_PREPARED: dict[int, tuple] = {}  # id(dyn) -> (dyn, its prepared FactoredModel)


def factored_model(dyn: Dynamics) -> FactoredModel:
    """The factoring over the joint trig variables and, as further variables, the opaque
    constants (sin, cos of general angles): so every coefficient is a rational number, and a
    product of constants folds when the kernel is built.

    Prepared once per closed form (the emit and the proof stage share it): every coefficient
    polynomial split, G chained, shared polynomials scaled to their uses."""
    cached = _PREPARED.get(id(dyn))
    if cached is not None and cached[0] is dyn:
        return cached[1]
    tv = dyn.variables
    generators = []
    for i in range(tv.n):
        generators += [tv.s(i), tv.c(i)] if tv.revolute[i] else [tv.q[i]]
    joints = tuple(generators)
    generators += [x for pair in tv.constant_pairs for x in pair]
    model = FactoredModel(dyn, tuple(generators), horner_generators=joints)
    n = dyn.ndof
    # every coefficient polynomial split first, so shared ones can be scaled to their uses
    for i in range(n):
        for j in range(n):
            model.piece(dyn.mass_matrix[i, j])
            for k in range(n):
                model.piece(dyn.christoffel_symbols[i][j][k])
    model.gravity_chain = _gravity_chain(model)
    model.rescale()
    _PREPARED.clear()  # one closed form at a time: no growth over a long session
    _PREPARED[id(dyn)] = (dyn, model)
    return model


def _gravity_chain(model: FactoredModel) -> list:
    """G_k as G_(k+1) plus a remainder where that remainder is shorter than G_k (serial
    chains: G_k holds the terms of every body beyond joint k)."""
    g = [sp.expand(e) for e in model.dyn.gravity_vector]
    chain = []
    for k in range(len(g)):
        if k + 1 < len(g):
            rest = sp.expand(g[k] - g[k + 1])
            if len(sp.Add.make_args(rest)) < len(sp.Add.make_args(g[k])):
                model.piece(rest)
                chain.append((k + 1, rest))
                continue
        model.piece(g[k])
        chain.append((None, g[k]))
    return chain


class FactoredKernels:
    """M, C, G, C dq + G and the feed-forward from a prepared `FactoredModel` (which it does
    not change), in any translation."""

    def __init__(self, model: FactoredModel, translate):
        self.model = model
        self.translate = translate  # SymPy expression -> the kernel's scalar (e.g. CasADi SX)
        self.dyn = model.dyn
        self._gravity = model.gravity_chain
        self._nodes: dict = {}  # shared key -> its translation, made on first use

    def _node(self, key):
        if key not in self._nodes:
            self._nodes[key] = self.translate(self.model.shared[key].expr)
        return self._nodes[key]

    def _value(self, expr):
        constant, factor, key = self.model.piece(expr)
        out = self.translate(constant) if constant != 0 else 0
        if key is not None:
            node = self._node(key)
            term = node if factor == 1 else self.translate(factor) * node
            out = term if isinstance(out, int) and out == 0 else out + term
        return out

    def mass_matrix(self) -> list[list]:
        n = self.dyn.ndof
        m = self.dyn.mass_matrix
        upper = {(i, j): self._value(m[i, j]) for i in range(n) for j in range(i, n)}
        return [[upper[min(i, j), max(i, j)] for j in range(n)] for i in range(n)]

    def gravity(self) -> list:
        out: list = [None] * len(self._gravity)
        for k in reversed(range(len(self._gravity))):
            base, expr = self._gravity[k]
            value = self._value(expr)
            out[k] = value if base is None else out[base] + value
        return out

    def _grouped(self, k: int, weights: dict):
        """sum over (i, j) of c_ijk * weights[i, j], grouped by shared polynomial (each one
        evaluated once and multiplied once)."""
        groups: dict = {}  # shared key -> [(factor, weight)]; None: the constant parts
        for (i, j), weight in weights.items():
            constant, factor, key = self.model.piece(self.dyn.christoffel_symbols[i][j][k])
            if constant != 0:
                groups.setdefault(None, []).append((constant, weight))
            if key is not None:
                groups.setdefault(key, []).append((factor, weight))
        total = 0
        for key, terms in groups.items():
            by_factor: dict = {}  # equal factors multiply one sum of weights
            for factor, weight in terms:
                previous = by_factor.get(factor, 0)
                by_factor[factor] = weight if _is_zero(previous) else previous + weight
            inner = 0
            for factor, weights in by_factor.items():
                term = weights if factor == 1 else self.translate(factor) * weights
                inner = term if _is_zero(inner) else inner + term
            if key is not None:
                inner = self._node(key) * inner
            total = inner if _is_zero(total) else total + inner
        return total

    def coriolis_matrix(self, dq: list) -> list[list]:
        """C_kj = sum_i c_ijk dq_i, eq. (2)."""
        n = self.dyn.ndof
        return [
            [self._grouped(k, {(i, j): dq[i] for i in range(n)}) for j in range(n)]
            for k in range(n)
        ]

    def feedforward(self, dq: list, dq_r: list | None, ddq_r: list | None) -> list:
        """M ddq_r + C(q, dq) dq_r + G; dq_r = dq gives C dq + G."""
        n = self.dyn.ndof
        mass = self.mass_matrix() if ddq_r is not None else None
        gravity = self.gravity()
        out = []
        for k in range(n):
            total = gravity[k]
            if dq_r is not None:
                weights = {(i, j): dq[i] * dq_r[j] for i in range(n) for j in range(n)}
                total = total + self._grouped(k, weights)
            if mass is not None:
                for j in range(n):
                    total = total + mass[k][j] * ddq_r[j]
            out.append(total)
        return out
