"""The PD+ control laws of section 2.3: linear, eq. (5)/(27), and nonlinear, eq. (6), (28)-(29).

Both laws are built once, symbolically, with the gains, alpha and beta as per-joint symbols
(`kp1`, `kv1`, `alpha1`, ...), so the generated code takes them as run-time arguments and the
proof stage reasons about every positive value at once. The spec's numbers travel alongside.

A law is its feedback -Kp(e) e - Kv(.) de plus the model feed-forward M(q) ddq_d + C(q, dq) dq_d
+ G(q), and, for joints with friction, F(dq_d) unless the spec turns it off
(`controller.friction_feedforward: false`). The feedback is symbolic here; the feed-forward is
the robot's: the generated kernels compute it by a Newton-Euler pass (`model.recursive`), and
`ControlLaws.torque` gives it in closed form for the proofs and tests that want it (only where
the closed form is affordable).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import sympy as sp

from ..model import Dynamics, RobotModel, model_of
from ..spec import TIME, GainSpec
from ..spec import names as reserved
from .gain_shapes import GAIN_SHAPES, GainShape


def _vector(prefix: str, n: int, **assumptions) -> tuple[sp.Symbol, ...]:
    # a spec's parameter may not take these names: the reader refuses the ones listed there
    assert prefix in reserved.JOINT_SYMBOL_PREFIXES, prefix
    return tuple(sp.Symbol(f"{prefix}{i + 1}", real=True, **assumptions) for i in range(n))


@dataclass(frozen=True)
class ControlSymbols:
    """Run-time inputs of the laws besides q, dq: desired motion and per-joint gains."""

    q_d: tuple[sp.Symbol, ...]
    dq_d: tuple[sp.Symbol, ...]
    ddq_d: tuple[sp.Symbol, ...]
    kp: tuple[sp.Symbol, ...]
    kv: tuple[sp.Symbol, ...]
    alpha: tuple[sp.Symbol, ...]
    beta: tuple[sp.Symbol, ...]

    @classmethod
    def for_ndof(cls, n: int) -> ControlSymbols:
        return cls(
            q_d=_vector("q_d", n),
            dq_d=_vector("dq_d", n),
            ddq_d=_vector("ddq_d", n),
            kp=_vector("kp", n, positive=True),
            kv=_vector("kv", n, positive=True),
            alpha=_vector("alpha", n, positive=True),
            beta=_vector("beta", n, positive=True),
        )


@dataclass(frozen=True)
class ControlLaw:
    """tau = -Kp(e) e - Kv(.) de + M(q) ddq_d + C(q, dq) dq_d + G(q); the feedback part."""

    name: str  # "linear" | "nonlinear"
    equation: str  # where the paper states it
    kp_shape: GainShape
    kv_shape: GainShape
    kv_argument: str  # "de" (eq. 29) or "e" (eq. 28)
    kp_matrix: sp.Matrix  # diagonal, function of e
    kv_matrix: sp.Matrix  # diagonal, function of de or e
    feedback: sp.Matrix  # -Kp(e) e - Kv(.) de
    gains: GainSpec | None  # the spec's values, if it gives them
    arguments: tuple[str, ...]  # run-time inputs, in the order of the generated functions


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
    lam = _vector("lambda", n, positive=True)
    kd = _vector("kd", n, positive=True)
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
    """The control stage's result: both laws over one set of symbols."""

    model: RobotModel
    symbols: ControlSymbols
    error: sp.Matrix  # e = q - q_d
    error_rate: sp.Matrix  # de = dq - dq_d
    linear: ControlLaw
    nonlinear: ControlLaw
    trajectory: DesiredTrajectory | None
    adaptive: AdaptiveLaw | None = None

    @property
    def laws(self) -> tuple[ControlLaw, ...]:
        return (self.linear, self.nonlinear)

    @property
    def spec(self):
        return self.model.spec

    @property
    def dynamics(self) -> Dynamics:
        """The closed form (raises `model.SizeBudgetExceeded` where it is not affordable)."""
        return self.model.closed_form()

    @property
    def friction_feedforward(self) -> bool:
        """The laws add F(dq_d), the joints' friction at the desired velocity."""
        return self.model.chain.has_friction and self.spec.friction_feedforward

    def reference_friction(self) -> sp.Matrix:
        """F(dq_d) when the laws feed friction forward, else zeros (SymPy, with tanh)."""
        chain = self.model.chain
        if not self.friction_feedforward:
            return sp.zeros(chain.ndof, 1)
        return sp.Matrix(
            [j.friction(v) for j, v in zip(chain.joints, self.symbols.dq_d, strict=True)]
        )

    def feedforward(self) -> sp.Matrix:
        """M(q) ddq_d + C(q, dq) dq_d + G(q) in closed form, expanded (both laws share it);
        without friction (`reference_friction`)."""
        return self._feedforward

    @cached_property
    def _feedforward(self) -> sp.Matrix:
        dyn = self.dynamics
        sym = self.symbols
        return (
            dyn.mass_matrix * sp.Matrix(sym.ddq_d)
            + dyn.coriolis_matrix * sp.Matrix(sym.dq_d)
            + dyn.gravity_vector
        ).applyfunc(sp.expand)

    def torque(self, law: ControlLaw) -> sp.Matrix:
        """The law's torque in closed form: feedback + feed-forward (+ F(dq_d))."""
        return law.feedback + self.feedforward() + self.reference_friction()


def gain_matrix(shape: GainShape, argument: sp.Matrix, gains, parameters) -> sp.Matrix:
    """diag(k_i(x_i)) with k_i = gain_i * shape(x_i, parameter_i), as eq. (7) and (29)."""
    n = len(gains)
    return sp.diag(*[shape.gain(argument[i], gains[i], parameters[i]) for i in range(n)])


def build_control_law(
    model: RobotModel,
    sym: ControlSymbols,
    name: str,
    kp_shape: GainShape,
    kv_shape: GainShape,
    kv_argument: str,
    gains: GainSpec | None,
) -> ControlLaw:
    q, dq = sp.Matrix(model.q), sp.Matrix(model.dq)
    e = q - sp.Matrix(sym.q_d)
    de = dq - sp.Matrix(sym.dq_d)
    kp = gain_matrix(kp_shape, e, sym.kp, sym.alpha)
    kv = gain_matrix(kv_shape, de if kv_argument == "de" else e, sym.kv, sym.beta)
    feedback = -kp * e - kv * de
    arguments = ["q", "dq", "q_d", "dq_d", "ddq_d", "kp", "kv"]
    if name == "nonlinear":
        arguments += ["alpha", "beta"]
    equation = "eq. (5), (27)" if name == "linear" else "eq. (6), (28)-(29)"
    return ControlLaw(
        name=name,
        equation=equation,
        kp_shape=kp_shape,
        kv_shape=kv_shape,
        kv_argument=kv_argument,
        kp_matrix=kp,
        kv_matrix=kv,
        feedback=feedback,
        gains=gains,
        arguments=tuple(arguments),
    )


def desired_trajectory(model: RobotModel) -> DesiredTrajectory | None:
    spec = model.spec
    if spec.trajectory is None:
        return None
    values = {} if model.symbolic else spec.numeric_parameters
    q_d = sp.Matrix([expr.xreplace(values) for expr in spec.trajectory])
    dq_d = q_d.diff(TIME)
    return DesiredTrajectory(q_d=q_d, dq_d=dq_d, ddq_d=dq_d.diff(TIME))


def build_control_laws(model: RobotModel | Dynamics) -> ControlLaws:
    """Both PD+ laws for the derived robot; the nonlinear law's shapes come from the spec.

    Takes the model stage's `RobotModel` (or a closed form already derived).
    """
    dyn = model_of(model) if isinstance(model, Dynamics) else model
    n = dyn.ndof
    sym = ControlSymbols.for_ndof(n)
    nonlinear_gains = dyn.spec.controllers.get("nonlinear")
    shapes = (
        (nonlinear_gains.kp_shape, nonlinear_gains.kv_shape, nonlinear_gains.kv_argument)
        if nonlinear_gains
        else ("inverse_abs", "inverse_abs", "de")
    )
    linear = build_control_law(
        dyn,
        sym,
        "linear",
        GAIN_SHAPES["constant"],
        GAIN_SHAPES["constant"],
        "de",
        dyn.spec.controllers.get("linear"),
    )
    nonlinear = build_control_law(
        dyn,
        sym,
        "nonlinear",
        dyn.spec.gain_shape(shapes[0]),
        dyn.spec.gain_shape(shapes[1]),
        shapes[2],
        nonlinear_gains,
    )
    q, dq = sp.Matrix(dyn.q), sp.Matrix(dyn.dq)
    return ControlLaws(
        model=dyn,
        symbols=sym,
        error=q - sp.Matrix(sym.q_d),
        error_rate=dq - sp.Matrix(sym.dq_d),
        linear=linear,
        nonlinear=nonlinear,
        trajectory=desired_trajectory(dyn),
        adaptive=build_adaptive_law(dyn, sym),
    )
