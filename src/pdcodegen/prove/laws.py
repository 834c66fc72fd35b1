"""The proofs of the control laws: a registry keyed by law family, and the tools they share.

Each law (`control.law.ControlLaw`) names its `family`; the proof stage asks the registry for
that family's obligations and runs them in two groups, as the report lists them: `first` right
after the law's kernel obligation, `second` after the gain-shape lemmas. The built-in families
register themselves (`pdplus`, `computed_torque`, `pd_gravity`); a new law registers its own
with `register`, and needs nothing else from this stage: its kernel obligation comes with its
kernel (`kernels.catalogue.law_claim`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import sympy as sp

from ..control.law import ControlLaw
from ..control.laws import ControlLaws
from . import lemmas, shapes
from .records import EXACT, PROVEN, REFUTED, Obligation, printed, printed_entries


@dataclass
class LawProofs:
    """What the obligations of one law family get: the laws, the generic model of `lemmas`, the
    LaTeX names of the report, and the shape integrals (computed once per shape)."""

    laws: ControlLaws
    generic: lemmas.GenericModel
    names: object
    integral: Callable[[object], shapes.ShapeIntegral]


# a family's obligations: (proofs, law) -> [(key, check)], in two groups (see the docstring)
Checks = Callable[[LawProofs, ControlLaw], list[tuple[str, Callable[[], Obligation]]]]
FAMILIES: dict[str, tuple[Checks, Checks]] = {}


def register(family: str, first: Checks, second: Checks | None = None) -> None:
    """Give every law of `family` these obligations (replacing what the family had)."""
    FAMILIES[family] = (first, second or (lambda proofs, law: []))


def checks(proofs: LawProofs, law: ControlLaw, group: int) -> list:
    """The obligations of `law` in group 0 (`first`) or 1 (`second`); a law of a family no
    proof registered gets none but its kernel's (the report lists what was proven)."""
    family = FAMILIES.get(law.family)
    return [] if family is None else family[group](proofs, law)


def _generic_identity(residual, names, **fields) -> Obligation:
    """A lemma decided by `residual` (over the generic model) expanding to zero."""
    if isinstance(residual, sp.MatrixBase):
        entries = [
            (f"({i + 1},{j + 1})" if residual.cols > 1 else f"({i + 1})", residual[i, j])
            for i in range(residual.rows)
            for j in range(residual.cols)
            if residual[i, j] != 0
        ]
        zero = not entries
        shown = None if zero else printed_entries(entries, names)
    else:
        zero = residual == 0
        shown = None if zero else printed(residual, names)
    return Obligation(
        method=EXACT,
        status=PROVEN if zero else REFUTED,
        residual=None if zero else shown.text,
        residual_latex=None if zero else shown.latex,
        **fields,
    )


GENERIC = (
    "Proven for every symmetric M(q) of {n} joints (entries undefined functions m_ij(q)) with "
    "C from its Christoffel symbols: SymPy expands the residual to zero. It applies to this "
    "robot's generated code by M-symmetric and C-christoffel."
)


def _friction(laws: ControlLaws):
    """Generic friction symbols for the lemmas, or None for a robot without friction."""
    if not laws.model.chain.has_friction:
        return None
    return lemmas.friction_symbols(laws.model.ndof, laws.friction_feedforward)


def _friction_text(laws: ControlLaws) -> tuple[str, str, str]:
    """(claim, LaTeX, detail) of the friction terms of the closed loop, or empty."""
    if not laws.model.chain.has_friction:
        return "", "", ""
    if laws.friction_feedforward:
        return (
            " - (F(dq) - F(dq_d))",
            r" - (F(\dot q) - F(\dot q_d))",
            " The plant has friction F(dq) (M ddq + C dq + G + F(dq) = tau) and the law feeds "
            "F(dq_d) forward; f_i, r_i stand for F_i(dq_i), F_i(dq_d,i), for every friction "
            "model.",
        )
    return (
        " - F(dq)",
        r" - F(\dot q)",
        " The plant has friction F(dq) (M ddq + C dq + G + F(dq) = tau), not compensated by the "
        "law (controller.friction_feedforward: false); f_i stands for F_i(dq_i).",
    )
