"""The control stage: every law of `LAW_BUILDERS` over one set of symbols, and the adaptive law.

The built-in laws: linear and nonlinear PD+ (`pdplus`, the paper's section 2.3), computed torque
(`computed_torque`) and PD with gravity compensation (`pd_gravity`). A law is a `law.ControlLaw`;
every later stage iterates `ControlLaws.laws`, so adding one is a builder appended here (or by a
caller: `LAW_BUILDERS` is an open list) plus its obligations in `prove.laws`. The feed-forward is
the robot's: the kernels compute each law's inverse-dynamics term by a Newton-Euler pass
(`model.recursive`), and `ControlLaws.torque` gives the torque in closed form for the proofs and
tests that want it (only where the closed form is affordable).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import sympy as sp

from ..model import Dynamics, RobotModel, model_of
from ..spec import TIME
from . import computed_torque, pd_gravity, pdplus
from .law import (
    ControlLaw,
    ControlSymbols,
    InverseDynamicsTerm,
    LawContext,
    gain_matrix,
    symbol_vector,
)

__all__ = ["ControlLaw", "ControlLaws", "ControlSymbols", "build_control_laws", "gain_matrix"]

# every law the tool builds, in the order it emits, proves and simulates them
LAW_BUILDERS: list = [pdplus.linear, pdplus.nonlinear, computed_torque.build, pd_gravity.build]


@dataclass(frozen=True)
class AdaptiveLaw:
    """The Slotine-Li adaptive law (Slotine and Li 1987), generated when the spec asks for it:

        dq_r = dq_d - Lambda e,  ddq_r = ddq_d - Lambda de,  s = dq - dq_r = de + Lambda e,
        tau = Y(q, dq, dq_r, ddq_r) theta^ - K_D s,  theta^' = -Gamma Y^T s,

    Lambda = diag(lambda_i), K_D = diag(kd_i), Gamma = gamma I, theta^ the caller's estimate of
    the standard parameters (`model.regressor`). Symbols are positive: the proofs hold for
    every positive gain."""

    lam: tuple[sp.Symbol, ...]
    kd: tuple[sp.Symbol, ...]
    gamma: sp.Symbol
    s: sp.Matrix  # de + Lambda e
    dq_r: sp.Matrix
    ddq_r: sp.Matrix
    gains: object  # spec.AdaptiveSpec: the default gains
    name: str = "adaptive"
    equation: str = "Slotine and Li (1987)"


def build_adaptive_law(model: RobotModel, sym: ControlSymbols) -> AdaptiveLaw | None:
    spec = model.spec
    if spec.adaptive is None:
        return None
    n = model.ndof
    lam = symbol_vector("lambda", n, positive=True)
    kd = symbol_vector("kd", n, positive=True)
    e = sp.Matrix(model.q) - sp.Matrix(sym.q_d)
    de = sp.Matrix(model.dq) - sp.Matrix(sym.dq_d)
    big_lambda = sp.diag(*lam)
    return AdaptiveLaw(
        lam=lam,
        kd=kd,
        gamma=sp.Symbol("gamma", positive=True),
        s=de + big_lambda * e,
        dq_r=sp.Matrix(sym.dq_d) - big_lambda * e,
        ddq_r=sp.Matrix(sym.ddq_d) - big_lambda * de,
        gains=spec.adaptive,
    )


@dataclass(frozen=True)
class DesiredTrajectory:
    """q_d(t) from the spec and its exact first and second derivatives."""

    q_d: sp.Matrix
    dq_d: sp.Matrix
    ddq_d: sp.Matrix


@dataclass(frozen=True)
class ControlLaws:
    """The control stage's result: every law over one set of symbols."""

    model: RobotModel
    symbols: ControlSymbols
    error: sp.Matrix  # e = q - q_d
    error_rate: sp.Matrix  # de = dq - dq_d
    laws: tuple[ControlLaw, ...]
    trajectory: DesiredTrajectory | None
    adaptive: AdaptiveLaw | None = None

    def law(self, name: str) -> ControlLaw:
        """The law of that `--controller` name (KeyError when there is none)."""
        for law in self.laws:
            if law.name == name:
                return law
        raise KeyError(name)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(law.name for law in self.laws)

    @property
    def linear(self) -> ControlLaw:
        return self.law(pdplus.LINEAR)

    @property
    def nonlinear(self) -> ControlLaw:
        return self.law(pdplus.NONLINEAR)

    @property
    def spec(self):
        return self.model.spec

    @property
    def dynamics(self) -> Dynamics:
        """The closed form (raises `model.SizeBudgetExceeded` where it is not affordable)."""
        return self.model.closed_form()

    @property
    def friction_feedforward(self) -> bool:
        """The laws add F at a reference velocity (PD+: F(dq_d)), the joints' friction."""
        return self.model.chain.has_friction and self.spec.friction_feedforward

    def friction_at(self, velocity) -> sp.Matrix:
        """F(v) of the robot's joints (SymPy, with tanh); zeros for v None."""
        chain = self.model.chain
        if velocity is None:
            return sp.zeros(chain.ndof, 1)
        return sp.Matrix([j.friction(v) for j, v in zip(chain.joints, velocity, strict=True)])

    def reference_friction(self) -> sp.Matrix:
        """F(dq_d) when the laws feed friction forward, else zeros (SymPy, with tanh)."""
        return self.friction_at(
            sp.Matrix(self.symbols.dq_d) if self.friction_feedforward else None
        )

    def feedforward(self) -> sp.Matrix:
        """M(q) ddq_d + C(q, dq) dq_d + G(q) in closed form, expanded (the PD+ laws share it);
        without friction (`reference_friction`)."""
        return self._feedforward

    @cached_property
    def _feedforward(self) -> sp.Matrix:
        sym = self.symbols
        return self.inverse_dynamics(sp.Matrix(sym.ddq_d), sp.Matrix(sym.dq_d))

    def inverse_dynamics(self, acceleration, rate) -> sp.Matrix:
        """M(q) a + C(q, dq) w + G(q) in closed form, expanded (None: a zero vector)."""
        dyn = self.dynamics
        out = dyn.gravity_vector
        if acceleration is not None:
            out = out + dyn.mass_matrix * acceleration
        if rate is not None:
            out = out + dyn.coriolis_matrix * rate
        return out.applyfunc(sp.expand)

    def model_term(self, term: InverseDynamicsTerm) -> sp.Matrix:
        """A law's inverse-dynamics term in closed form, friction included."""
        sym = self.symbols
        if term.acceleration == sp.Matrix(sym.ddq_d) and term.rate == sp.Matrix(sym.dq_d):
            base = self.feedforward()
        else:
            base = self.inverse_dynamics(term.acceleration, term.rate)
        return base + self.friction_at(term.friction_at)

    def torque(self, law: ControlLaw) -> sp.Matrix:
        """The law's torque in closed form: feedback + its inverse-dynamics term."""
        return law.feedback + self.model_term(law.model_term)


def desired_trajectory(model: RobotModel) -> DesiredTrajectory | None:
    spec = model.spec
    if spec.trajectory is None:
        return None
    q_d = sp.Matrix(spec.trajectory if model.symbolic else spec.resolved.trajectory)
    dq_d = q_d.diff(TIME)
    return DesiredTrajectory(q_d=q_d, dq_d=dq_d, ddq_d=dq_d.diff(TIME))


def build_control_laws(model: RobotModel | Dynamics, builders=None) -> ControlLaws:
    """Every law of `builders` (default `LAW_BUILDERS`) for the derived robot.

    Takes the model stage's `RobotModel` (or a closed form already derived).
    """
    dyn = model_of(model) if isinstance(model, Dynamics) else model
    sym = ControlSymbols.for_ndof(dyn.ndof)
    q, dq = sp.Matrix(dyn.q), sp.Matrix(dyn.dq)
    ctx = LawContext(
        model=dyn,
        symbols=sym,
        error=q - sp.Matrix(sym.q_d),
        error_rate=dq - sp.Matrix(sym.dq_d),
        friction_feedforward=dyn.chain.has_friction and dyn.spec.friction_feedforward,
    )
    laws = tuple(build(ctx) for build in (LAW_BUILDERS if builders is None else builders))
    names = [law.name for law in laws]
    assert len(set(names)) == len(names), f"two laws of one name: {names}"
    return ControlLaws(
        model=dyn,
        symbols=sym,
        error=ctx.error,
        error_rate=ctx.error_rate,
        laws=laws,
        trajectory=desired_trajectory(dyn),
        adaptive=build_adaptive_law(dyn, sym),
    )
