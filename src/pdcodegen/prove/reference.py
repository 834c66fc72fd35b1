"""Compare a spec's printed reference model (e.g. the paper's eq. 22-26) with the derivation.

A difference is a finding for the reader, never a failed obligation: the first-principles
derivation stands. Entries are compared as trig polynomials in normal form (`trigpoly`), so
"the same" means the same function of q and dq. A numeric reference is compared coefficient by
coefficient against its printed precision (`tolerance`); a symbolic one exactly, against the
derivation that keeps the spec's parameters as symbols, and its difference is shown in them.
"""

from __future__ import annotations

import sympy as sp

from ..model.closed_form import Dynamics, derive
from ..spec import ReferenceSpec
from .records import DOES_NOT_HOLD, EXACT, HOLDS, Finding, ReferenceEntry, printed

MATRICES = (("mass_matrix", "M(q)"), ("coriolis_matrix", "C(q, dq)"), ("gravity_vector", "G(q)"))


def _coefficients(expr: sp.Expr, generators) -> list[sp.Expr]:
    if expr == 0:
        return []
    return sp.Poly(expr, *generators).coeffs()


def _simplified(expr: sp.Expr, generators) -> sp.Expr:
    """Each coefficient simplified on its own: parameters may sit inside sin/cos (delta_e)."""
    if expr == 0:
        return expr
    poly = sp.Poly(expr, *generators)
    return sum(
        (
            sp.trigsimp(sp.simplify(c))
            * sp.Mul(*(g**p for g, p in zip(generators, m, strict=True)))
            for m, c in poly.terms()
        ),
        sp.Integer(0),
    )


def _rounded(expr: sp.Expr) -> sp.Expr:
    """Six significant digits, evaluated at 30 first so that cancelling terms stay exact enough."""
    return sp.N(sp.N(expr, 30), 6)


def _compact(expr: sp.Expr, symbolic: bool) -> sp.Expr:
    """A difference regrouped into sums of angles (cos(q1 + q2 - delta_e)), when that is cheap."""
    if expr != 0 and sp.count_ops(expr) < 200:
        expr = sp.trigsimp(expr)
    return expr if symbolic else _rounded(expr)


def compare_reference(dyn: Dynamics, ref: ReferenceSpec, index: int, names) -> list[Finding]:
    """One finding per printed matrix of `ref`, with its entries side by side."""
    spec = dyn.spec
    if not ref.symbolic and spec.free_parameters:
        # printed numbers compare with the derived numbers: with a parameter left null there
        # are none, so the comparison is not made (it is not a disagreement)
        return [_unchecked(ref, index, key, label, spec) for key, label in MATRICES
                if getattr(ref, key) is not None]  # fmt: skip
    tv = dyn.variables
    derived_model = dyn
    if ref.symbolic and not dyn.symbolic:
        derived_model = derive(spec, symbolic=True)
    values = spec.numeric_parameters
    generators = [s for _, s, _ in tv.trig_pairs] + [c for _, _, c in tv.trig_pairs] + list(tv.dq)
    generators += [tv.q[i] for i in range(tv.n) if not tv.revolute[i]]
    findings = []
    for key, label in MATRICES:
        printed_matrix = getattr(ref, key)
        if printed_matrix is None:
            continue
        derived = getattr(derived_model, key)
        entries = []
        for i in range(printed_matrix.rows):
            for j in range(printed_matrix.cols):
                ref_entry = printed_matrix[i, j]
                if not ref.symbolic:
                    ref_entry = ref_entry.xreplace(values)
                mine = derived[i, j]
                if not ref.symbolic:
                    mine = mine.xreplace(values)
                difference = _simplified(tv.normal_form(tv.from_q(ref_entry) - mine), generators)
                numeric = tv.normal_form(difference.xreplace(values))
                size = _size(_coefficients(numeric, generators))
                within = difference == 0 if ref.symbolic else size <= float(ref.tolerance)
                shown = _simplified(mine, generators) if ref.symbolic else _rounded(mine)
                where = f"({i + 1},{j + 1})" if printed_matrix.cols > 1 else f"({i + 1})"
                entries.append(
                    ReferenceEntry(
                        matrix=label,
                        index=where,
                        reference=printed(
                            printed_matrix[i, j]
                            if ref.symbolic
                            else _rounded(printed_matrix[i, j]),
                            names,
                        ),
                        derived=printed(dyn.in_q(shown), names),
                        difference=printed(_compact(dyn.in_q(difference), ref.symbolic), names),
                        size=size,
                        within_tolerance=bool(within),
                    )
                )
        findings.append(
            _finding(dyn, ref, index, key, label, entries, printed_matrix, derived, values, names)
        )
    return findings


def _size(coefficients) -> float | None:
    """The largest |coefficient|, to six digits; None where a coefficient holds a parameter the
    spec leaves symbolic (a symbolic reference is still decided exactly, by difference == 0)."""
    values = [sp.N(c) for c in coefficients]
    if not all(v.is_number for v in values):
        return None
    return float(f"{max((abs(float(v)) for v in values), default=0.0):.6g}")


def shown_size(size: float | None) -> str:
    """A size as the report writes it."""
    return "not known (a parameter is symbolic)" if size is None else f"{size:g}"


def _unchecked(ref, index: int, key: str, label: str, spec) -> Finding:
    free = ", ".join(sorted(s.name for s in spec.free_parameters))
    return Finding(
        id=f"reference-{index + 1}-{key}",
        claim=f"{ref.source}: the printed {label} equals the derived one",
        equation=ref.source,
        method="coefficient comparison to printed precision",
        status="not checked",
        detail=f"The printed {label} is numeric and the spec leaves {free} symbolic (null): "
        "the comparison needs their values. Give them values, or print the reference in the "
        "spec's parameter symbols (symbolic: true).",
        claim_latex=f"printed ${sp.latex(sp.Symbol(label.split('(')[0]))}$ = derived",
    )


def _finding(
    dyn, ref, index, key, label, entries, printed_matrix, derived, values, names
) -> Finding:
    off = [e for e in entries if not e.within_tolerance]
    how = (
        "exactly, in the spec's parameter symbols"
        if ref.symbolic
        else f"coefficient by coefficient, tolerance {float(ref.tolerance):g} (printed precision)"
    )
    detail = f"Compared {how}; size = largest |coefficient| of reference - derived"
    detail += " with the spec's parameter values put in." if ref.symbolic else "."
    if off:
        known = [e for e in off if e.size is not None]
        residual = "; ".join(
            f"{e.matrix} {e.index}: {e.difference.text} (size {shown_size(e.size)})" for e in off
        )
        detail += f" {len(off)} of {len(entries)} entries differ"
        if known:
            worst = max(known, key=lambda e: e.size)
            detail += f"; the largest is {worst.index}, size {worst.size:g}"
        detail += "."
        if key == "coriolis_matrix":
            detail += _coriolis_note(dyn, ref, printed_matrix, derived, values)
        if key == "mass_matrix" and printed_matrix != printed_matrix.T:
            detail += " The printed matrix is not symmetric."
    else:
        residual = None
        detail += f" All {len(entries)} entries agree."
    return Finding(
        id=f"reference-{index + 1}-{key}",
        claim=f"{ref.source}: the printed {label} equals the derived one",
        equation=ref.source,
        method=EXACT if ref.symbolic else "coefficient comparison to printed precision",
        status=HOLDS if not off else DOES_NOT_HOLD,
        residual=residual,
        detail=detail,
        claim_latex=f"printed ${sp.latex(sp.Symbol(label.split('(')[0]))}$ = derived",
        entries=tuple(entries),
    )


def _coriolis_note(dyn, ref, printed_matrix, derived, values) -> str:
    """A C that differs may still give the same C(q, dq) dq: say which kind of difference it is."""
    tv = dyn.variables
    dq = sp.Matrix(tv.dq)
    gap = (printed_matrix.applyfunc(tv.from_q) * dq - derived * dq).xreplace(values)
    gap = tv.normal_form(gap)
    tolerance = 0 if ref.symbolic else float(ref.tolerance)
    generators = [s for _, s, _ in tv.trig_pairs] + [c for _, _, c in tv.trig_pairs] + list(tv.dq)
    size = max(
        (abs(float(sp.N(c))) for g in gap for c in _coefficients(g, generators)), default=0.0
    )
    if size <= tolerance:
        return (
            " The printed C gives the same C(q, dq) dq (the same equations of motion) but is"
            " not the Christoffel form of eq. (2)-(3)."
        )
    return ""
