"""Exact trigonometric polynomials in s_i = sin(q_i), c_i = cos(q_i) for revolute joints.

Every expression the derivation produces is a polynomial in these (and in prismatic q_i). Reduced
modulo s_i^2 + c_i^2 - 1 (no power of s_i above one) the representation is unique, so an identity
holds exactly when the normal form of its difference is zero: that is the proof stage's workhorse.
The opaque sin/cos pairs of constant angles (`chain.ConstantTable`) are reduced the same way.

Exact arithmetic can grow without bound on a large arm, so `TrigRing` honours a size budget
(`term_budget`): a reduced polynomial of more terms than the budget raises `SizeBudgetExceeded`.
Polynomials that each stay small can still add up to hours of work (many of them, a long
chain), so it honours a work budget too (`work_budget`): the term operations of every product
and reduction are counted, and past the budget `WorkBudgetExceeded` is raised. Both count
terms, not seconds, so whether a proof fits does not depend on the machine or its load.
"""

from __future__ import annotations

from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass
from math import comb

import sympy as sp
from sympy.polys.domains import EX, QQ
from sympy.polys.rings import PolyElement, PolyRing, sring


class SizeBudgetExceeded(Exception):
    """An exact computation outgrew the term budget it was given (see `term_budget`)."""

    def __init__(self, terms: int, budget: int):
        self.terms, self.budget = terms, budget
        super().__init__(f"a polynomial reached {terms} terms (budget {budget})")


class WorkBudgetExceeded(SizeBudgetExceeded):
    """An exact computation did more term operations than its work budget (`work_budget`)."""

    def __init__(self, operations: int, budget: int):
        self.terms, self.budget = operations, budget
        Exception.__init__(self, f"{operations} term operations (budget {budget})")


_TERM_BUDGET: ContextVar[int | None] = ContextVar("term_budget", default=None)
# [budget, used] of the innermost `work_budget` block, or None
_WORK_BUDGET: ContextVar[list[int] | None] = ContextVar("work_budget", default=None)


@contextmanager
def work_budget(operations: int | None):
    """Within the block, products and reductions are charged their size in terms (a product
    len(a) len(b), a reduction its input's length: what they cost, machine-independently);
    past `operations` in all they raise `WorkBudgetExceeded`. An inner block has its own
    count (a cached closed form computed inside another check costs what it costs anywhere)."""
    token = _WORK_BUDGET.set(None if operations is None else [operations, 0])
    try:
        yield
    finally:
        _WORK_BUDGET.reset(token)


def _charge(cost: int) -> None:
    work = _WORK_BUDGET.get()
    if work is not None:
        work[1] += cost
        if work[1] > work[0]:
            raise WorkBudgetExceeded(work[1], work[0])


@contextmanager
def term_budget(terms: int | None):
    """Within the block, a reduced ring element of more than `terms` terms raises."""
    token = _TERM_BUDGET.set(terms)
    try:
        yield
    finally:
        _TERM_BUDGET.reset(token)


def joint_coordinates(n: int) -> tuple[tuple[sp.Symbol, ...], tuple[sp.Symbol, ...]]:
    """The joint positions q1..qn and velocities dq1..dqn shared by every stage."""
    q = tuple(sp.Symbol(f"q{i + 1}", real=True) for i in range(n))
    dq = tuple(sp.Symbol(f"dq{i + 1}", real=True) for i in range(n))
    return q, dq


@dataclass(frozen=True)
class TrigVariables:
    """Joint coordinates and, for each revolute joint, the symbols standing for sin and cos."""

    q: tuple[sp.Symbol, ...]
    dq: tuple[sp.Symbol, ...]
    revolute: tuple[bool, ...]
    # (sin, cos) symbol pairs of constant angles kept opaque (chain.ConstantTable.trig_pairs)
    constant_pairs: tuple[tuple[sp.Symbol, sp.Symbol], ...] = ()

    @classmethod
    def for_joints(cls, joint_types: tuple[str, ...], constant_pairs=()) -> TrigVariables:
        q, dq = joint_coordinates(len(joint_types))
        return cls(
            q=q,
            dq=dq,
            revolute=tuple(j == "revolute" for j in joint_types),
            constant_pairs=tuple(constant_pairs),
        )

    @property
    def n(self) -> int:
        return len(self.q)

    def s(self, i: int) -> sp.Symbol:
        return sp.Symbol(f"s{i + 1}", real=True)

    def c(self, i: int) -> sp.Symbol:
        return sp.Symbol(f"c{i + 1}", real=True)

    @property
    def trig_pairs(self) -> tuple[tuple[int, sp.Symbol, sp.Symbol], ...]:
        return tuple((i, self.s(i), self.c(i)) for i in range(self.n) if self.revolute[i])

    def to_q(self, expr):
        """Replace s_i, c_i by sin(q_i), cos(q_i): the form users and other libraries read."""
        mapping = {}
        for i, s, c in self.trig_pairs:
            mapping[s] = sp.sin(self.q[i])
            mapping[c] = sp.cos(self.q[i])
        return expr.xreplace(mapping)

    def from_q(self, expr):
        """Rewrite an expression in sin/cos of q as a polynomial (sums of angles expanded)."""
        expr = sp.sympify(expr)
        revolute_q = {self.q[i] for i, _, _ in self.trig_pairs}
        if not expr.free_symbols & revolute_q:
            return expr
        expr = sp.expand_trig(expr)
        mapping = {}
        for i, s, c in self.trig_pairs:
            mapping[sp.sin(self.q[i])] = s
            mapping[sp.cos(self.q[i])] = c
        expr = expr.xreplace(mapping)
        leftover = expr.free_symbols & revolute_q
        if leftover:
            raise ValueError(
                f"cannot write {expr} as a polynomial in sin/cos of {sorted(map(str, leftover))}"
            )
        return expr

    def normal_form(self, expr):
        """The unique reduced form: expanded, with every s_i of degree at most one."""
        if isinstance(expr, sp.MatrixBase):
            return expr.applyfunc(self.normal_form)
        expr = sp.expand(expr)
        pairs = [(s, c) for _, s, c in self.trig_pairs] + list(self.constant_pairs)
        for s, c in pairs:
            if not expr.has(s):
                continue
            expr = expr.replace(
                lambda e, s=s: e.is_Pow and e.base == s and e.exp.is_Integer and e.exp >= 2,
                lambda e, s=s, c=c: s ** (e.exp % 2) * (1 - c**2) ** (e.exp // 2),
            )
            expr = sp.expand(expr)
        return expr

    def diff(self, expr, i: int):
        """d expr / d q_i, for an expression in polynomial form (chain rule through s_i, c_i)."""
        if isinstance(expr, sp.MatrixBase):
            return expr.applyfunc(lambda e: self.diff(e, i))
        if not self.revolute[i]:
            return sp.diff(expr, self.q[i])
        s, c = self.s(i), self.c(i)
        return sp.diff(expr, s) * c - sp.diff(expr, c) * s

    def time_derivative(self, expr, extra: dict[sp.Symbol, sp.Expr] | None = None):
        """d/dt along q' = dq: sum_i d expr/d q_i dq_i (+ d expr/d x * x' for each given x)."""
        if isinstance(expr, sp.MatrixBase):
            return expr.applyfunc(lambda e: self.time_derivative(e, extra))
        total = sum((self.diff(expr, i) * self.dq[i] for i in range(self.n)), sp.Integer(0))
        for x, rate in (extra or {}).items():
            total += sp.diff(expr, x) * rate
        return total

    def is_zero(self, expr) -> bool:
        """Exact identity test: the normal form is the zero polynomial."""
        if isinstance(expr, sp.MatrixBase):
            return all(self.is_zero(e) for e in expr)
        return self.normal_form(expr) == 0


def _coefficients(inputs, variables) -> object:
    """QQ, or the rational functions over QQ of the symbols that appear in a denominator (a
    run-time mass in a combined centre of mass, m3 c / (m3 + mp)): as ring generators beside
    their reciprocals such a symbol would make equal expressions look different, as
    coefficients every element has one reduced form."""
    denominators: set[sp.Symbol] = set()
    for expr in inputs:
        for power in expr.atoms(sp.Pow):
            if power.exp.is_negative and power.exp.is_Integer:
                denominators |= power.base.free_symbols
    denominators -= set(variables)
    if not denominators:
        return QQ
    return QQ.frac_field(*sorted(denominators, key=lambda s: s.name))


class TrigRing:
    """The derivation's fast arithmetic: sparse polynomials over the rationals (exact specs).

    Generators are the trig variables s_i, c_i, the prismatic q_i, the dq_i and every other atom of
    the inputs (parameters, cos(delta_e), sqrt(3), ...), all treated as independent. Multiplying
    and reducing these is what `sp.expand` spends minutes on for a 6-joint arm. Converting back
    with `expr` gives exactly the expression `normal_form` gives: both are the unique reduced
    polynomial, and SymPy evaluates relations among the other atoms (sqrt(3)**2 = 3) on the way.
    """

    def __init__(self, tv: TrigVariables, inputs):
        base = [
            v for i in range(tv.n) for v in ((tv.s(i), tv.c(i)) if tv.revolute[i] else (tv.q[i],))
        ]
        self.variables = tv
        inputs = [sp.sympify(e) for e in inputs]
        # the coordinates and the opaque sin/cos pairs stay generators: their relations
        # (s^2 + c^2 = 1) are what the normal form applies
        kept = [*base, *tv.dq, *(x for pair in tv.constant_pairs for x in pair)]
        self.ring, _ = sring([*base, *tv.dq, *inputs], domain=_coefficients(inputs, kept))
        if any(e.has(sp.Float) for e in inputs):
            # specs are exact; a caller's floats stay floats, as `sp.expand` keeps them
            self.ring = PolyRing(self.ring.symbols, EX)
        index = {g: k for k, g in enumerate(self.ring.symbols)}
        pairs = [(s, c) for _, s, c in tv.trig_pairs] + [
            (s, c) for s, c in tv.constant_pairs if s in index and c in index
        ]
        self._trig_index = tuple((index[s], index[c]) for s, c in pairs)
        self._gen = dict(zip(self.ring.symbols, self.ring.gens, strict=True))
        self.zero, self.one = self.ring.zero, self.ring.one

    def element(self, expr) -> PolyElement:
        """An input expression (built from the atoms given at construction) as a ring element."""
        return self.ring.from_expr(sp.sympify(expr))

    def gen(self, symbol: sp.Symbol) -> PolyElement:
        return self._gen[symbol]

    @staticmethod
    def expr(p: PolyElement) -> sp.Expr:
        return p.as_expr()

    def product(self, a: PolyElement, b: PolyElement) -> PolyElement:
        """a * b, reduced; within a term budget it refuses products that would outgrow it."""
        budget = _TERM_BUDGET.get()
        if budget is not None and len(a) * len(b) > 64 * budget:
            raise SizeBudgetExceeded(len(a) * len(b), budget)
        _charge(len(a) * len(b))
        return self.reduce(a * b)

    def reduce(self, p: PolyElement) -> PolyElement:
        """Every s_i^k, k >= 2, replaced by s_i^(k mod 2) (1 - c_i^2)^(k div 2): `normal_form`."""
        budget = _TERM_BUDGET.get()
        if budget is not None and len(p) > 4 * budget:
            raise SizeBudgetExceeded(len(p), budget)  # before the reduction itself gets costly
        _charge(len(p))
        if not self._trig_index or all(
            monom[ks] < 2 for monom in p.itermonoms() for ks, _ in self._trig_index
        ):
            if budget is not None and len(p) > budget:
                raise SizeBudgetExceeded(len(p), budget)
            return p
        terms = list(p.iterterms())
        for ks, kc in self._trig_index:
            reduced = []
            for monom, coeff in terms:
                half, rest = divmod(monom[ks], 2)
                if not half:
                    reduced.append((monom, coeff))
                    continue
                for k in range(half + 1):
                    new = list(monom)
                    new[ks] = rest
                    new[kc] += 2 * k
                    reduced.append((tuple(new), coeff * (-1) ** k * comb(half, k)))
            terms = reduced
        out: dict = {}
        for monom, coeff in terms:
            out[monom] = out.get(monom, 0) + coeff
        result = self.ring.from_dict({m: c for m, c in out.items() if c})
        if budget is not None and len(result) > budget:
            raise SizeBudgetExceeded(len(result), budget)
        return result

    def diff(self, p: PolyElement, i: int) -> PolyElement:
        """d p / d q_i, reduced (chain rule through s_i, c_i as in `TrigVariables.diff`)."""
        tv = self.variables
        if not tv.revolute[i]:
            return p.diff(self._gen[tv.q[i]])
        s, c = self._gen[tv.s(i)], self._gen[tv.c(i)]
        return self.reduce(p.diff(s) * c - p.diff(c) * s)
