"""Render a `ProofReport` as proof.md (Jinja2 template, LaTeX) and proof.json; deterministic.

Nothing time- or machine-dependent is written: no timings (they go to the console), no absolute
paths, sorted JSON keys, numbers printed from exact values or rounded to fixed digits.
"""

from __future__ import annotations

import json
from pathlib import Path

import sympy as sp

from ..safe_text import Code, escape, name
from ..templating import preamble, render
from ..versions import tool_versions
from .records import latex_names
from .reference import shown_size

MODEL_MAX_DOF = 3  # larger models are not typeset: their entries run to pages

SCOPE_CHECKED = [
    "General lemmas, for this number of joints and every symmetric M(q) with C from its "
    "Christoffel symbols: dM/dt - 2C skew-symmetric, dM/dt = C + C^T, the Euler-Lagrange form of "
    "eq. (1), the closed-loop error equation (12) of both PD+ laws, and V' = -de^T Kv de exactly "
    "along the closed loop for every q, dq, q_d(t), dq_d, ddq_d and every positive gain.",
    "This robot: M = M^T and M > 0 for all q (by the method each says), and that every "
    "generated kernel computes the model (exactly where the closed form fits its budget, "
    "otherwise sampled and labelled so): with M-symmetric and C-christoffel the lemmas apply to "
    "the generated controller.",
    "Both PD+ laws: the gain structure (7)-(8); Lemma 1 for each proportional gain shape; the "
    "closed form of the integral term (14); whether Kv is bounded away from zero; the bound on "
    "the feedback torque.",
    "Together these give, for the tracking error (e, de): V is positive definite and radially "
    "unbounded in de and in e (M > 0 uniformly over q for revolute joints, by continuity on the "
    "torus; Lemma 1), and V' <= 0. So the origin e = de = 0 is uniformly stable and every "
    "trajectory's error stays bounded (V(t) <= V(0)); in addition int_0^oo de^T Kv de dt <= V(0).",
]
SCOPE_CITED = [
    "Asymptotic convergence (e, de) -> 0. Section 3 uses LaSalle's invariance principle, which is "
    "for autonomous systems; with a moving q_d(t) the closed loop (12) is time-varying, so LaSalle "
    "does not apply{lasalle}. For the linear law, global asymptotic stability rests "
    "on Matrosov's theorem as used by Paden and Panja (1988); for the nonlinear law on Kelly and "
    "Carelli (1996). Neither is machine-checked here, nor are their side conditions (e.g. bounded "
    "q_d, dq_d, ddq_d; for inverse-abs Kv, which is not bounded away from zero, any condition "
    "that needs a uniform dissipation bound).",
    "For regulation (constant q_d) the closed loop is autonomous and LaSalle applies to the "
    "checked V' = -de^T Kv de: the largest invariant set in {de = 0} is e = 0 when Kp(e) e = 0 "
    "only at e = 0, which the structure (7) with k_p,i > 0 gives.",
    "That M is the true inertia of the described links (the kinematics and mass properties): "
    "checked against Pinocchio in the test suite, not in this report.",
    "Everything holds for the rigid-body model of eq. (1): no friction, actuator dynamics or "
    "delays; exact arithmetic on the symbolic model, not on the generated floating-point code.",
]


def _latex_or_text(latex: str | None, text: str):
    """The generator's LaTeX (its own markup, safe in a table cell), else plain text to escape.

    Claims and residuals are written by the proof stage from SymPy expressions; the plain
    `claim` may quote spec text (a reference's source), so only the LaTeX is marked `Code`.
    """
    return Code(latex.replace("|", r"\|")) if latex else text


def _obligation_view(o) -> dict:
    return {
        "id": name(o.id),
        "claim_latex": Code(o.claim_latex) if o.claim_latex else o.claim,
        "claim_cell": _latex_or_text(o.claim_latex, o.claim),
        "equation": o.equation,
        "method": o.method,
        "status": o.status,
        "residual": Code(o.residual) if o.residual else None,  # printed SymPy, in a code block
        "residual_latex": Code(o.residual_latex) if o.residual_latex else None,
        "detail": o.detail,
        "entries": [_entry_view(e) for e in getattr(o, "entries", ())],
    }


def _entry_view(e) -> dict:
    def cell(p):  # printed SymPy expressions: math, or a code span when too long for LaTeX
        return Code("$" + p.latex.replace("|", r"\|") + "$") if p.latex else Code(f"`{p.text}`")

    return {
        "matrix": e.matrix,
        "index": e.index,
        "reference": cell(e.reference),
        "derived": cell(e.derived),
        "difference": cell(e.difference),
        "size": shown_size(e.size),
        "within_tolerance": e.within_tolerance,
    }


def _model_view(laws) -> dict | None:
    if laws.model.ndof > MODEL_MAX_DOF or not laws.model.has_proof_closed_form():
        return None
    dyn = laws.dynamics
    names = latex_names(dyn.ndof)

    def tex(m):
        return Code(sp.latex(dyn.in_q(m), symbol_names=names))

    return {"M": tex(dyn.mass_matrix), "C": tex(dyn.coriolis_matrix), "G": tex(dyn.gravity_vector)}


def _scope_cited(laws) -> list[str]:
    """SCOPE_CITED, its last line saying which model: rigid bodies, or with the drives."""
    chain = laws.model.chain
    # a finding is named only where the report has findings (the paper's arms)
    lasalle = " (finding paper-lasalle)" if laws.spec.paper_findings else ""
    cited = [SCOPE_CITED[0].format(lasalle=lasalle), *SCOPE_CITED[1:]]
    if not (chain.has_armature or chain.has_friction):
        return cited
    drives = (("armature", chain.has_armature), ("friction", chain.has_friction))
    parts = [p for p, on in drives if on]
    return [
        *cited[:-1],
        "Everything holds for the rigid-body model of eq. (1) with the joints' "
        f"{' and '.join(parts)} as the spec gives them (the table above): no other friction, "
        "actuator dynamics or delays; exact arithmetic on the symbolic model, not on the "
        "generated floating-point code.",
    ]


def _base_view(laws) -> dict | None:
    """The base parameters of a robot whose code has a regressor: count, each one's
    combination of standard parameters, and how beta was found (exactly or sampled)."""
    if not laws.spec.regressor:
        return None
    from ..model import regressor as reg

    chain = laws.model.chain
    base = reg.base_parameters(chain)
    values = base.values(reg.standard_parameters(chain))
    return {
        "rank": base.rank,
        "size": base.size,
        "exact": base.exact,
        "note": base.note,
        "rows": [
            {"name": name, "expression": _shown(expr), "value": f"{value:.6g}"}
            for name, expr, value in zip(base.base_names, base.expressions(), values, strict=True)
        ],
    }


def _shown(expr: sp.Expr) -> str:
    """A base parameter's combination; a sampled, non-rational coefficient (a least-squares
    solve, whose last digits depend on the CPU's BLAS) to 6 significant digits, as the values."""
    floats = {f: sp.Float(f, 6) for f in expr.atoms(sp.Float)}
    return sp.sstr(expr.xreplace(floats) if floats else expr)


def _runtime_view(laws) -> list[dict]:
    """The run-time parameters with their defaults and ranges, when the robot has any."""
    ranges = laws.spec.runtime_ranges
    return [{"name": s.name, "default": sp.sstr(v), "range": r} for s, v, r in ranges]


def _drive_view(laws) -> list[dict]:
    """Armature and friction per joint, when the robot has any."""
    chain = laws.model.chain
    if not (chain.has_armature or chain.has_friction):
        return []
    return [
        {
            "joint": f"{i + 1} ({joint.name})",
            "armature": sp.sstr(joint.armature),
            "viscous": sp.sstr(joint.viscous),
            "coulomb": sp.sstr(joint.coulomb),
            "width": sp.sstr(joint.coulomb_velocity) if joint.coulomb != 0 else "-",
        }
        for i, joint in enumerate(chain.joints)
    ]


def _law_view(law) -> dict:
    names = latex_names(law.kp_matrix.rows)
    gains = None
    if law.gains is not None:
        g = law.gains
        gains = {
            "kp": ", ".join(map(sp.sstr, g.kp)),
            "kv": ", ".join(map(sp.sstr, g.kv)),
            "alpha": ", ".join(map(sp.sstr, g.alpha)) if g.alpha else None,
            "beta": ", ".join(map(sp.sstr, g.beta)) if g.beta else None,
        }
    texts = law.texts
    return {
        "name": law.name,
        "equation": law.equation,
        "torque": Code(texts.report_latex or texts.claim_latex),
        "gains_text": Code(
            texts.gains_text
            # the shapes' descriptions may come from the spec (its own shapes): escaped
            or f"proportional shape {escape(law.kp_shape.description, 'markdown')}; derivative "
            f"shape {escape(law.kv_shape.description, 'markdown')}{texts.report_note}"
        ),
        "kp_latex": Code(sp.latex(law.kp_matrix, symbol_names=names))
        if law.kp_matrix.rows <= MODEL_MAX_DOF
        else None,
        "kv_latex": Code(sp.latex(law.kv_matrix, symbol_names=names))
        if law.kv_matrix.rows <= MODEL_MAX_DOF
        else None,
        "gains": gains,
    }


def _lyapunov_verdict(report) -> str:
    """Which of the two Lyapunov arguments holds, from the statuses found (not assumed)."""
    found = {f.id: f.status for f in report.findings}
    proven = {o.id: o.status for o in report.obligations}
    keys = [key for key in ("lyapunov-linear", "lyapunov-nonlinear") if key in proven]
    tracking = ", ".join(f"`{key}` {proven[key]}" for key in keys)
    form = (
        "The tracking form "
        "$V = \\tfrac12\\dot e^\\top M\\dot e + \\int_0^{e}\\delta^\\top K_p(\\delta)\\,d\\delta$, "
        f"$e = q - q_d$, $\\dot e = \\dot q - \\dot q_d$: {tracking}."
    )
    checked = [
        f"for {case} it {found[key]}"
        for case, key in (
            ("regulation", "paper-eq18-regulation"),
            ("tracking", "paper-eq18-tracking"),
        )
        if key in found
    ]
    if not checked:  # not one of the paper's arms: its printed argument is not checked here
        return Code(form)
    return Code(
        "The paper's argument in its own variables (eq. 13-18, with $\\dot q$ and eq. 16 "
        f"$\\dot{{\\tilde q}} = \\dot q$): {', '.join(checked)}. {form}"
    )


def _scope_checked(report) -> list[str]:
    lines = list(SCOPE_CHECKED) + [law.texts.scope for law in report.laws.laws if law.texts.scope]
    pd = next((o for o in report.obligations if o.id == "M-positive-definite"), None)
    if pd is not None and pd.status != "proven":
        lines.append(
            f"Caveat for this robot: M-positive-definite is {pd.status} ({pd.method}), so the "
            "positive definiteness of V in de, and with it the conclusions above, rest on that "
            "evidence rather than on a proof."
        )
    sampled = [
        o.id
        for o in report.obligations
        if (o.id.startswith("kernel-") or o.id == "C-christoffel") and o.status != "proven"
    ]
    if sampled:
        lines.append(
            f"Caveat for this robot: {', '.join(sampled)} are not proven exactly (the closed "
            "form is over its budget); that the generated code computes the model rests on the "
            "sampled evidence each reports, while the lemmas about the model are proven."
        )
    return lines


def render_files(report) -> dict[str, str]:
    spec = report.laws.spec
    counts = {s: report.count(s) for s in ("proven", "refuted", "not proven")}
    off = [f for f in report.findings if f.status != "holds"]
    markdown = preamble(spec, "markdown") + render(
        "report/proof.md.jinja",
        robot=name(spec.name),
        spec_file=Path(spec.path).name,
        ndof=spec.ndof,
        summary=report.summary_line(),
        counts=counts,
        obligations=[_obligation_view(o) for o in report.obligations],
        findings=[_obligation_view(f) for f in report.findings],
        findings_off=len(off),
        model=_model_view(report.laws),
        laws=[_law_view(law) for law in report.laws.laws],
        lyapunov_verdict=_lyapunov_verdict(report),
        scope_checked=_scope_checked(report),
        scope_cited=_scope_cited(report.laws),
        inputs=[{"file": f, "sha256": d} for f, d in spec.inputs],
        notes=list(spec.notes),
        drive=_drive_view(report.laws),
        runtime=_runtime_view(report.laws),
        base=_base_view(report.laws),
        friction_feedforward=report.laws.friction_feedforward,
    )
    body = {
        "generator": {"name": "pdcodegen", "tool_versions": tool_versions()},
        "spec": {
            "file": Path(spec.path).name,
            "name": spec.name,
            "sha256": spec.sha256,
            **(
                {"inputs": [{"file": f, "sha256": d} for f, d in spec.inputs]}
                if spec.inputs
                else {}
            ),
            **({"notes": list(spec.notes)} if spec.notes else {}),
        },
        "summary": {
            "obligations": len(report.obligations),
            **counts,
            "findings": len(report.findings),
            "findings_not_holding": len(off),
            "any_refuted": report.refuted,
        },
        "obligations": [o.record() for o in report.obligations],
        "findings": [f.record() for f in report.findings],
        "scope": {
            "machine_checked": _scope_checked(report),
            "cited_not_checked": _scope_cited(report.laws),
        },
    }
    return {"proof.md": markdown, "proof.json": json.dumps(body, indent=2, sort_keys=True) + "\n"}
