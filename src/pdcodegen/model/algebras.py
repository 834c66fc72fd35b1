"""The algebras the recursions (`recursive`) run on, besides plain floats.

- `SXAlgebra`: CasADi SX, q symbolic, the chain's constants as doubles (run-time parameters
  translated into SX when the kernels take them): what the emitted kernels are built from.
- `RingAlgebra`: exact trig polynomials (`trigpoly.TrigRing`): what the proof stage compares
  with the closed form.

The regressor (`regressor`) subclasses both, with the inertial parameters as symbols.
"""

from __future__ import annotations

import casadi as ca
import sympy as sp
from sympy.polys.rings import PolyElement

from . import recursive
from .chain import Chain
from .trigpoly import TrigRing


class SXAlgebra(recursive.Algebra):
    """The recursions on CasADi SX: q symbolic, the chain's constants as doubles."""

    def __init__(self, chain: Chain, q: ca.SX, runtime=None):
        super().__init__(chain)
        self._trig = {}
        self.q = q
        self.runtime = runtime  # a SympyToSX for run-time parameters (inputs p), or None

    def constant(self, expr):
        expr = sp.sympify(expr)
        if self.runtime is not None and expr.free_symbols & set(self.chain.runtime):
            # opaque sin/cos constants as their 40-digit values; the parameters as inputs p
            return self.runtime(sp.expand(expr.xreplace(self.chain.constants.values)))
        return self.chain.value(expr)

    def cos_sin(self, i: int):
        if i not in self._trig:
            self._trig[i] = (ca.cos(self.q[i]), ca.sin(self.q[i]))
        return self._trig[i]

    def coordinate(self, i: int):
        return self.q[i]

    def turn(self, previous, constant, i=None, sign=1):
        """cos and sin of the angle sum itself: one pair per frame (see `Algebra.turn`)."""
        joints, fixed = previous if previous is not None else (None, sp.Integer(0))
        fixed = fixed + sp.sympify(constant or 0)
        if i is not None:
            term = self.q[i] if sign == 1 else -self.q[i]
            joints = term if joints is None else joints + term
        if joints is None:
            c, s = self.chain.constants.cos_sin(fixed)
            return (None, fixed), self.number(c), self.number(s)
        angle = joints if fixed == 0 else joints + self.chain.value(fixed)
        return (joints, fixed), ca.cos(angle), ca.sin(angle)


class RingAlgebra(recursive.Algebra):
    """The recursions on exact ring elements: s_i, c_i, q_i generators, constants exact."""

    def __init__(self, chain: Chain, tr: TrigRing):
        super().__init__(chain)
        self.tr = tr
        self.tv = tr.variables

    def constant(self, expr):
        return self.tr.element(expr)

    def cos_sin(self, i):
        return self.tr.gen(self.tv.c(i)), self.tr.gen(self.tv.s(i))

    def coordinate(self, i):
        return self.tr.gen(self.tv.q[i])

    def settle(self, values):
        return [self.tr.reduce(v) if isinstance(v, PolyElement) else v for v in values]
