"""Records of the proof stage: obligations, findings and how their expressions are printed.

An `Obligation` is a claim the generated controller relies on (exit status 1 if one is refuted);
a `Finding` is something the paper prints that the reader should know about: it never changes
the exit status. Both carry plain text for proof.json and LaTeX for proof.md.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

PROVEN, REFUTED, NOT_PROVEN = "proven", "refuted", "not proven"
HOLDS, DOES_NOT_HOLD = "holds", "does not hold"

# The methods an obligation or finding may name, so the report's vocabulary stays fixed.
EXACT = "exact symbolic identity"
BOUND = "symbolic bound"
# a general lemma (proven for any robot of the given structure) whose hypotheses were checked
# exactly on this robot
LEMMA = "general lemma, hypotheses checked exactly"
BUDGET = "not attempted: over its budget"
ROOTS = "Sturm/root counting"
READING = "reading of the printed text"
CITED = "cited"


def sampled(count: int) -> str:
    return f"sampled numerically ({count} seeded states)"


MAX_TEXT = 1200  # residuals longer than this are cut in the report (the full size is stated)


@dataclass(frozen=True)
class Printed:
    """One expression as plain text and as LaTeX (None when too long to typeset usefully)."""

    text: str
    latex: str | None


_RECORD_FIELDS = ("id", "claim", "equation", "method", "status", "residual", "detail")


@dataclass(frozen=True)
class Obligation:
    """One property the stability argument rests on, with how it was checked and the outcome."""

    id: str
    claim: str
    equation: str
    method: str
    status: str  # proven | refuted | not proven
    residual: str | None = None
    detail: str = ""
    seconds: float = 0.0  # console only: never written into the report files
    claim_latex: str = ""
    residual_latex: str | None = None
    # console only, like `seconds`: a sampled check's largest backward error, whose digits
    # depend on the CPU (the files state a bound, `kernels.stated_bound`)
    measured: float | None = None

    def record(self) -> dict:
        """One proof.json record (the issue's keys id, claim, method, status, residual, ...)."""
        return {key: getattr(self, key) for key in _RECORD_FIELDS}


@dataclass(frozen=True)
class ReferenceEntry:
    """One entry of a printed reference matrix next to the derived one."""

    matrix: str
    index: str
    reference: Printed
    derived: Printed
    difference: Printed
    # largest |coefficient| of the difference (parameters at the spec's values); None where a
    # parameter is symbolic
    size: float | None
    within_tolerance: bool

    def record(self) -> dict:
        return {
            "matrix": self.matrix,
            "index": self.index,
            "reference": self.reference.text,
            "derived": self.derived.text,
            "difference": self.difference.text,
            "size": self.size,
            "within_tolerance": self.within_tolerance,
        }


@dataclass(frozen=True)
class Finding:
    """A statement of the paper (or a printed reference) checked against the derivation."""

    id: str
    claim: str
    equation: str
    method: str
    status: str  # holds | does not hold
    residual: str | None = None
    detail: str = ""
    seconds: float = 0.0
    claim_latex: str = ""
    residual_latex: str | None = None
    entries: tuple[ReferenceEntry, ...] = field(default=())

    def record(self) -> dict:
        out = {key: getattr(self, key) for key in _RECORD_FIELDS}
        if self.entries:
            out["entries"] = [e.record() for e in self.entries]
        return out


def latex_names(n: int) -> dict[sp.Symbol, str]:
    """LaTeX for the joint, trajectory and gain symbols, in the paper's notation."""
    names: dict[sp.Symbol, str] = {}
    for i in range(1, n + 1):
        for name, tex in (
            (f"q{i}", f"q_{{{i}}}"),
            (f"dq{i}", f"\\dot q_{{{i}}}"),
            (f"ddq{i}", f"\\ddot q_{{{i}}}"),
            (f"q_d{i}", f"q_{{d{i}}}"),
            (f"dq_d{i}", f"\\dot q_{{d{i}}}"),
            (f"ddq_d{i}", f"\\ddot q_{{d{i}}}"),
            (f"kp{i}", f"k_{{p{i}}}"),
            (f"kv{i}", f"k_{{v{i}}}"),
            (f"alpha{i}", f"\\alpha_{{{i}}}"),
            (f"beta{i}", f"\\beta_{{{i}}}"),
        ):
            names[sp.Symbol(name, real=True)] = tex
            names[sp.Symbol(name, real=True, positive=True)] = tex
    return names


def printed(expr, names: dict[sp.Symbol, str]) -> Printed:
    """Plain text and LaTeX of an expression; long ones are cut, saying how long they were."""
    text = sp.sstr(expr)
    if len(text) > MAX_TEXT:
        return Printed(f"{text[:MAX_TEXT]} ... (cut: {len(text)} characters in all)", None)
    return Printed(text, sp.latex(expr, symbol_names=names))


def printed_entries(entries: list[tuple[str, sp.Expr]], names: dict[sp.Symbol, str]) -> Printed:
    """Nonzero entries of a residual matrix as '(i,j): expr; ...'."""
    parts = [(label, printed(value, names)) for label, value in entries]
    text = "; ".join(f"{label}: {p.text}" for label, p in parts)
    if len(text) > MAX_TEXT:
        text = f"{text[:MAX_TEXT]} ... (cut: {len(text)} characters in all)"
    if any(p.latex is None for _, p in parts) or len(parts) > 6:
        return Printed(text, None)
    return Printed(text, ",\\quad ".join(f"{label}\\colon\\ {p.latex}" for label, p in parts))
