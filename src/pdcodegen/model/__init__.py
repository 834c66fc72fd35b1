"""Stage 2: the robot's dynamics, from the spec.

`build_model(spec)` returns a `RobotModel`: the kinematic chain (`chain`), which the recursive
kernels (`recursive`) walk, and, on demand, the exact closed form M(q), C(q, dq), G(q) of eq. (1)
(`closed_form`), which the proofs compare the kernels with. Building the chain costs nothing
whatever the robot; the closed form grows fast with the number of joints and general geometry,
so it is computed only when asked for, within budgets that count terms, never seconds
(`trigpoly.term_budget`, `trigpoly.work_budget` and its total size), so that whether a robot
has one, and every proof that uses it, is the same on any machine and under any load.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..errors import SpecError
from ..spec import RobotSpec
from .chain import Chain, build_chain, runtime_unused
from .closed_form import Dynamics, closed_form
from .kinematics import variables_of
from .trigpoly import SizeBudgetExceeded, TrigVariables, term_budget, work_budget

# Terms a reduced polynomial of the closed form may have. The paper's arms need tens, the
# PUMA 560 about 200; a general 7-joint arm needs far more than any budget that stays fast.
CLOSED_FORM_TERMS = 4000
# Term operations of its derivation in all (the Kinova Gen3 and the Panda do 4e5 before one
# polynomial outgrows CLOSED_FORM_TERMS, the UR5e 1e5 to finish): a chain of many joints
# whose polynomials each stay small stops here.
CLOSED_FORM_OPERATIONS = 1_000_000
# Terms of M, C and G in all, for the proofs (`proof_closed_form`): what the exact checks
# convert, expand and compare costs in proportion to it (the UR5e has 1745, the PUMA 560
# 1483; an xArm6-like arm, each polynomial within CLOSED_FORM_TERMS, about 9200).
CLOSED_FORM_TOTAL_TERMS = 5000


class ClosedFormTooLarge(SizeBudgetExceeded):
    """The closed form was derived but has more terms in all than the proofs may handle
    (`RobotModel.proof_closed_form`)."""

    def __init__(self, terms: int, budget: int):
        self.terms, self.budget = terms, budget
        Exception.__init__(self, f"M, C and G have {terms} terms in all (budget {budget})")


@dataclass
class RobotModel:
    """The derive stage's result: the spec, its chain, its variables, the closed form on demand."""

    spec: RobotSpec
    chain: Chain
    variables: TrigVariables
    symbolic: bool = False
    _closed: Dynamics | SizeBudgetExceeded | None = field(default=None, repr=False)

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def ndof(self) -> int:
        return self.chain.ndof

    @property
    def q(self):
        return self.variables.q

    @property
    def dq(self):
        return self.variables.dq

    def closed_form(self, terms: int | None = CLOSED_FORM_TERMS) -> Dynamics:
        """The exact closed form; raises `SizeBudgetExceeded` when it outgrows `terms`.

        Computed once; a failure is remembered too (the budget is deterministic)."""
        if self._closed is None:
            try:
                with term_budget(terms), work_budget(CLOSED_FORM_OPERATIONS):
                    self._closed = closed_form(self.spec, self.chain, self.symbolic)
            except SizeBudgetExceeded as exc:
                self._closed = exc
        if isinstance(self._closed, SizeBudgetExceeded):
            raise self._closed
        return self._closed

    def has_closed_form(self) -> bool:
        try:
            self.closed_form()
        except SizeBudgetExceeded:
            return False
        return True

    def proof_closed_form(self) -> Dynamics:
        """The closed form for the exact proofs and the report: `closed_form`, and
        `ClosedFormTooLarge` when M, C and G have more than `CLOSED_FORM_TOTAL_TERMS` terms in
        all (the proofs then take their other routes; emit and the Python API still get it)."""
        dyn = self.closed_form()
        size = dyn.total_terms()
        if size > CLOSED_FORM_TOTAL_TERMS:
            raise ClosedFormTooLarge(size, CLOSED_FORM_TOTAL_TERMS)
        return dyn

    def has_proof_closed_form(self) -> bool:
        try:
            self.proof_closed_form()
        except SizeBudgetExceeded:
            return False
        return True


def build_model(spec: RobotSpec, symbolic: bool = False) -> RobotModel:
    """The spec's robot: its chain and variables (cheap); the closed form comes when asked."""
    chain = build_chain(spec, symbolic)
    for symbol in runtime_unused(chain):
        index = spec.runtime.index(symbol)
        raise SpecError(
            spec.path, f"runtime[{index}]",
            f"{symbol.name!r} reaches no kernel: no mass, centre of mass, inertia, length, "
            "gravity or drive of the model depends on it (a payload on the last body is "
            "`payload: {mass, com, inertia}`; see docs/spec-format.md)",
        )  # fmt: skip
    return RobotModel(spec=spec, chain=chain, variables=variables_of(chain), symbolic=symbolic)


def model_of(dynamics: Dynamics) -> RobotModel:
    """A `RobotModel` around a closed form already derived (tests and callers that have one)."""
    return RobotModel(
        spec=dynamics.spec,
        chain=dynamics.chain,
        variables=dynamics.variables,
        symbolic=dynamics.symbolic,
        _closed=dynamics,
    )


__all__ = [
    "CLOSED_FORM_TERMS",
    "Chain",
    "Dynamics",
    "RobotModel",
    "SizeBudgetExceeded",
    "build_chain",
    "build_model",
    "model_of",
]
