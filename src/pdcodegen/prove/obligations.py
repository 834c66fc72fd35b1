"""Proof stage: check every property the paper's stability argument rests on (sections 2-3).

Three kinds of obligation, each decided exactly where that can be done:

- general lemmas, proven for the n at hand over an arbitrary symmetric M(q) with its
  Christoffel C (`lemmas`): the skew-symmetry of dM/dt - 2C, dM/dt = C + C^T, the
  Euler-Lagrange form of eq. (1), the closed-loop error equation (12) and V' = -de^T Kv de for
  each law, the LDL^T solve of the forward dynamics. Their cost does not depend on the robot.
- facts about this robot: M symmetric and positive definite (`positive_definite`), and that
  every generated kernel computes the model (`kernels`): exactly where the closed form fits its
  term budget, otherwise at seeded states, and then reported "not proven (sampled)".
- the gain shapes (`shapes`): Lemma 1, positivity, bounds, by closed-form integrals and limits.

Gains, alpha and beta are positive symbols, so a proven law holds for every positive gain, not
only the spec's. Every obligation's cost is bounded by counts (`budget`: terms, term
operations, states), never by seconds; over a count it is "not proven (budget)". A wall-clock
safety stop behind the counts ends the run with an error; it never decides a status. The
paper's own statements, checked as printed, are findings (`paper`, for specs
that ask with `paper_findings: true`; `reference` for printed models a spec gives): they inform,
they never change the exit status.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, replace

import sympy as sp

from ..control.gain_shapes import GAIN_SHAPES, GainShape
from ..control.laws import ControlLaw, ControlLaws
from ..model import SizeBudgetExceeded
from . import lemmas, shapes
from .budget import CallBudgetExceeded, safety_stop
from .kernels import TOLERANCE, exact_checks, numeric_checks, stated_bound
from .paper import paper_findings
from .positive_definite import m_positive_definite
from .records import (
    BOUND,
    BUDGET,
    EXACT,
    LEMMA,
    NOT_PROVEN,
    PROVEN,
    REFUTED,
    Finding,
    Obligation,
    latex_names,
    printed,
    printed_entries,
    sampled,
)
from .reference import compare_reference
from .report import render_files


@dataclass(frozen=True)
class ProofReport:
    """The proof stage's result: obligations (they decide the exit status) and findings."""

    laws: ControlLaws
    obligations: list[Obligation]
    findings: list[Finding]

    @property
    def refuted(self) -> bool:
        return any(o.status == REFUTED for o in self.obligations)

    def count(self, status: str) -> int:
        return sum(o.status == status for o in self.obligations)

    def summary_line(self) -> str:
        off = sum(f.status != "holds" for f in self.findings)
        line = (
            f"{self.laws.model.name}: {len(self.obligations)} obligations: "
            f"{self.count(PROVEN)} proven, {self.count(REFUTED)} refuted, "
            f"{self.count(NOT_PROVEN)} not proven"
        )
        if not self.findings:
            return line
        # findings judge printed text (the spec asked for them), never this robot's code
        return (
            f"{line}; {len(self.findings)} findings about equations as printed in "
            f"{printed_sources(self.laws.spec)} ({off} do not hold)"
        )

    def files(self) -> dict[str, str]:
        """{"proof.md": ..., "proof.json": ...}: deterministic text, no times, no paths."""
        return render_files(self)


def printed_sources(spec) -> str:
    """What the findings of `spec` are about, in words."""
    sources = ["the paper"] * bool(spec.paper_findings)
    sources += ["the spec's references"] * bool(spec.references)
    return " and ".join(sources)


def prove(
    laws: ControlLaws, kernels=None, log=print, extra_shapes: Iterable[GainShape] = ()
) -> ProofReport:
    """Check every obligation and finding for `laws` and its generated `kernels` (built here
    when not given); `log` gets one line each, with its time.

    Lemma 1 is checked for the shapes the laws use, every shape registered in `GAIN_SHAPES`
    (a user may pick any of them in a spec) and `extra_shapes`.
    """
    model = laws.model
    if kernels is None and not laws.spec.free_parameters:
        from ..emit.casadi_kernels import build_kernels

        kernels = build_kernels(laws)
    names = latex_names(model.ndof)
    generic = lemmas.generic_model(model.q, model.dq)
    evidence = _Evidence(laws, kernels)
    checked_shapes: dict[str, GainShape] = {}
    registered = [GAIN_SHAPES[name] for name in sorted(GAIN_SHAPES)]
    for shape in [law.kp_shape for law in laws.laws] + registered + list(extra_shapes):
        checked_shapes.setdefault(shape.name, shape)
    integrals: dict[str, shapes.ShapeIntegral] = {}

    def integral(shape: GainShape) -> shapes.ShapeIntegral:
        if shape.name not in integrals:
            integrals[shape.name] = shapes.integral(shape)
        return integrals[shape.name]

    checks: list[tuple[str, Callable[[], Obligation]]] = [
        ("M-symmetric", lambda: m_symmetric(laws, names)),
        ("M-positive-definite", lambda: m_positive_definite(model)),
        ("C-christoffel", lambda: evidence.obligation("coriolis_matrix")),
        ("Mdot-2C-skew", lambda: skew_symmetry(generic)),
        ("Mdot-C-CT", lambda: mdot_is_c_plus_ct(generic)),
        ("euler-lagrange", lambda: euler_lagrange(generic)),
        ("kernel-mass_matrix", lambda: evidence.obligation("mass_matrix")),
        ("kernel-gravity", lambda: evidence.obligation("gravity")),
        ("kernel-forward_dynamics", lambda: evidence.obligation("forward_dynamics")),
    ]
    for law in laws.laws:
        checks += [
            (
                f"kernel-pdplus_{law.name}",
                lambda law=law: evidence.obligation(f"pdplus_{law.name}"),
            ),
            (f"closed-loop-{law.name}", lambda law=law: closed_loop(laws, law, generic, names)),
            (f"Kp-structure-{law.name}", lambda law=law: kp_structure(laws, law)),
        ]
    checks += [
        (f"lemma1-{shape.name}", lambda shape=shape: lemma1(shape, integral(shape)))
        for shape in checked_shapes.values()
    ]
    for law in laws.laws:
        checks += [
            (
                f"integral-term-{law.name}",
                lambda law=law: integral_term(laws, law, integral(law.kp_shape), names),
            ),
            (
                f"lyapunov-{law.name}",
                lambda law=law: lyapunov(laws, law, integral(law.kp_shape), generic, names),
            ),
            (f"Kv-positive-definite-{law.name}", lambda law=law: kv_positive_definite(law)),
            (f"Kv-lower-bound-{law.name}", lambda law=law: kv_lower_bound(law)),
            (f"feedback-bound-{law.name}", lambda law=law: feedback_bound(laws, law)),
        ]
    if model.chain.has_friction:
        checks += [
            ("kernel-friction", lambda: evidence.obligation("friction")),
            ("friction-dissipative", lambda: friction_dissipative(laws)),
        ]
    if kernels is not None and any(k.name == "regressor" for k in kernels):
        from .adaptive import regressor_obligations

        # the regressor's friction columns are F(dq_r): the adaptive loop compares F(dq) with it
        friction = lemmas.friction_symbols(model.ndof, True) if model.chain.has_friction else None
        checks += regressor_obligations(laws, kernels, generic, friction)
    obligations = [_timed(key, check, log) for key, check in checks]

    findings: list[Finding] = []
    finding_checks = list(_finding_checks(laws, names))
    if finding_checks:
        log(
            f"findings: the spec asks for checks of equations as printed in "
            f"{printed_sources(laws.spec)}: a finding judges that text, not this robot or its code"
        )
    for key, check in finding_checks:
        findings += _timed_findings(key, check, log)
    return ProofReport(laws=laws, obligations=obligations, findings=findings)


def _finding_checks(laws: ControlLaws, names):
    """The paper's statements (when the spec asks) and the spec's printed references."""
    spec = laws.spec
    checks = []
    if spec.paper_findings or spec.references:
        try:
            dyn = laws.model.proof_closed_form()
        except SizeBudgetExceeded as exc:
            return [("findings", lambda exc=exc: _findings_over_budget(exc))]
        if spec.paper_findings:
            mdot = dyn.variables.time_derivative(dyn.mass_matrix)
            checks += [(f"paper-{k}", c) for k, c in enumerate(paper_findings(laws, mdot, names))]
        for k, ref in enumerate(spec.references):
            checks.append(
                (f"reference-{k + 1}", lambda k=k, ref=ref: compare_reference(dyn, ref, k, names))
            )
    return checks


def _findings_over_budget(exc) -> Finding:
    return Finding(
        id="findings-not-checked",
        claim="the paper's statements and printed references the spec asks to check",
        equation="paper_findings, references",
        method=BUDGET,
        status="not checked",
        detail=f"They compare with the closed form, which outgrew its term budget ({exc}).",
    )


def _budget_obligation(key: str, exc: Exception) -> Obligation:
    return Obligation(
        id=key,
        claim=f"{key} (not decided)",
        equation="",
        method=BUDGET,
        status=NOT_PROVEN,
        detail=f"Stopped: {exc}. Reported as not proven (budget), never as proven.",
    )


def _timed(key: str, check: Callable[[], Obligation], log) -> Obligation:
    """Run one check; its time goes to the console only (`Obligation.seconds`)."""
    start = time.perf_counter()
    with safety_stop(key):
        try:
            result = check()
        except CallBudgetExceeded as exc:  # a count, the same on every machine
            result = _budget_obligation(key, exc)
    seconds = time.perf_counter() - start
    # the measured digits depend on the CPU: the console shows them, the files a bound
    measured = "" if result.measured is None else f" (backward error {result.measured:.2e})"
    log(f"prove: {result.id:<32} {result.status:<11}{measured} {seconds:7.2f} s")
    return replace(result, seconds=seconds)


def _timed_findings(key: str, check, log) -> list[Finding]:
    start = time.perf_counter()
    with safety_stop(key):
        try:
            result = check()
        except CallBudgetExceeded as exc:
            result = Finding(id=key, claim=key, equation="", method=BUDGET, status="not checked",
                             detail=f"Stopped: {exc}.")  # fmt: skip
    found = result if isinstance(result, list) else [result]
    seconds = (time.perf_counter() - start) / len(found)
    for f in found:
        log(f"finding: {f.id:<30} {f.status:<13} {seconds:7.2f} s")
    return [replace(f, seconds=seconds) for f in found]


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


# --- model properties, section 2.1-2.2 -------------------------------------------------------


def m_symmetric(laws: ControlLaws, names) -> Obligation:
    """M = M^T: exactly on the closed form where it fits, else from the structure of M."""
    fields = dict(
        id="M-symmetric",
        claim="M(q) = M(q)^T for all q",
        claim_latex=r"$M(q) = M(q)^\top\ \forall q$",
        equation="Property 1",
    )
    model = laws.model
    bodies = model.chain.bodies
    asymmetric = [
        i + 1
        for i, b in enumerate(bodies)
        if any(sp.expand(p.inertia - p.inertia.T) != sp.zeros(3) for p in b.parts)
    ]
    if asymmetric:
        return Obligation(
            method=EXACT,
            status=REFUTED,
            residual=f"the inertia tensors of bodies {asymmetric} are not symmetric",
            **fields,
        )
    structure = (
        "M = sum_i m_i Jv_i^T Jv_i + Jw_i^T I_i Jw_i (the kinetic energy) with every inertia "
        "tensor I_i symmetric (checked exactly), so M^T = M for every q; the generated kernel "
        "(CRBA) computes one value per pair (i, j) and writes it to both entries."
    )
    try:
        dyn = model.proof_closed_form()
    except SizeBudgetExceeded:
        return Obligation(method=LEMMA, status=PROVEN, detail=structure, **fields)
    residual = dyn.variables.normal_form(dyn.mass_matrix - dyn.mass_matrix.T)
    zero = all(e == 0 for e in residual)
    return Obligation(
        method=EXACT,
        status=PROVEN if zero else REFUTED,
        residual=None if zero else "M - M^T has nonzero entries in normal form",
        detail="Normal form of M - M^T is zero entry by entry. " + structure,
        **fields,
    )


def skew_symmetry(generic: lemmas.GenericModel) -> Obligation:
    return _generic_identity(
        lemmas.skew_residual(generic),
        {},
        id="Mdot-2C-skew",
        claim="dM/dt - 2C(q, dq) is skew-symmetric",
        claim_latex=r"$N = \dot M - 2C,\ N + N^\top = 0$",
        equation="Property 2, eq. (4)",
        detail="Residual N + N^T, dM/dt = sum_k dM/dq_k dq_k. " + GENERIC.format(n=generic.n),
    )


def mdot_is_c_plus_ct(generic: lemmas.GenericModel) -> Obligation:
    return _generic_identity(
        lemmas.mass_rate_residual(generic),
        {},
        id="Mdot-C-CT",
        claim="dM/dt = C + C^T",
        claim_latex=r"$\dot M = C + C^\top$",
        equation="eq. (4)",
        detail="Residual dM/dt - C - C^T. " + GENERIC.format(n=generic.n),
    )


def euler_lagrange(generic: lemmas.GenericModel) -> Obligation:
    return _generic_identity(
        lemmas.euler_lagrange_residual(generic),
        {},
        id="euler-lagrange",
        claim="M ddq + C dq + G equals the Euler-Lagrange equations of T = 1/2 dq^T M dq and P",
        claim_latex=r"$\frac{d}{dt}\frac{\partial T}{\partial\dot q} - "
        r"\frac{\partial T}{\partial q} + \frac{\partial P}{\partial q} = "
        r"M\ddot q + C\dot q + G$",
        equation="eq. (1)",
        detail="With G = dP/dq for an arbitrary potential P(q). "
        + GENERIC.format(n=generic.n)
        + " That the kernels' G is the gradient of this robot's potential energy is "
        "kernel-gravity; that M is the inertia of the described links is checked against "
        "Pinocchio in the test suite.",
    )


class _Evidence:
    """The kernel checks, computed once (exact where affordable, numeric always)."""

    def __init__(self, laws: ControlLaws, kernels):
        self.laws, self.kernels = laws, kernels
        self._exact = None
        self._numeric = None

    def _compute(self):
        if self._numeric is None and self.kernels is not None:
            self._numeric = numeric_checks(self.laws, self.kernels)
        if self._exact is None:
            algorithms = self.kernels[0].algorithms if self.kernels else {}
            self._exact = exact_checks(self.laws, algorithms)

    def obligation(self, kernel: str) -> Obligation:
        self._compute()
        exact, numeric = self._exact, self._numeric
        fields = _KERNEL_CLAIMS[kernel](self.laws)
        if numeric is None:  # symbolic parameters: no code, only the algorithm can be checked
            return self._symbolic(kernel, exact, fields)
        residual = numeric.residuals[kernel]
        fields["measured"] = residual
        measured = (
            f"The floating-point kernel agrees with {_SAMPLED_REFERENCE.get(kernel, _ENERGY)}"
            f" at {numeric.states} seeded states: "
            f"largest backward error {stated_bound(residual)} (tolerance {TOLERANCE:g}; "
            f"{_MEASURE[kernel]})."
        )
        if not residual <= TOLERANCE:  # also a NaN: a kernel that gives no number is refuted
            return Obligation(
                method=sampled(numeric.states),
                status=REFUTED,
                residual=f"largest backward error {stated_bound(residual)}",
                detail=measured,
                **fields,
            )
        verdict = _exact_verdict(kernel, exact, self.laws.model.ndof)
        if verdict is True:
            return Obligation(
                method=EXACT,
                status=PROVEN,
                detail=self._how(kernel) + " " + measured,
                **fields,
            )
        if isinstance(verdict, str) and exact.skipped is None:
            return Obligation(
                method=EXACT, status=REFUTED, residual=verdict, detail=self._how(kernel), **fields
            )
        return Obligation(
            method=sampled(numeric.states),
            status=NOT_PROVEN,
            detail=f"Not checked exactly: {exact.skipped}. " + measured,
            **fields,
        )

    def _how(self, kernel: str) -> str:
        laws = self.laws
        friction = laws.model.chain.has_friction and (
            kernel == "forward_dynamics" or laws.friction_feedforward
        )
        return _EXACT_HOW[kernel] + (_FRICTION_HOW.get(kernel, "") if friction else "")

    def _symbolic(self, kernel: str, exact, fields: dict) -> Obligation:
        verdict = _exact_verdict(kernel, exact, self.laws.model.ndof)
        unused = (
            " The spec leaves parameters symbolic, so no code is generated; this holds for "
            "every value of them."
        )
        if verdict is True:
            return Obligation(
                method=EXACT, status=PROVEN, detail=self._how(kernel) + unused, **fields
            )
        if isinstance(verdict, str) and exact.skipped is None:
            return Obligation(
                method=EXACT, status=REFUTED, residual=verdict, detail=self._how(kernel), **fields
            )
        return Obligation(
            method=BUDGET,
            status=NOT_PROVEN,
            detail=f"Not checked exactly: {exact.skipped}; with symbolic parameters there is "
            "no code to sample either.",
            **fields,
        )


# what each kernel's backward error divides by (`kernels.Scales`), in the report's words
_MEASURE = {
    "mass_matrix": "|error of M_ij| / sqrt(M_ii M_jj)",
    "coriolis_matrix": "|error of C_kj| / (sum of |Christoffel terms| + sqrt(M_kk M_jj) |dq|_1)",
    "gravity": "|error of G_j| / (|g| sum_i m_i |Jv_i[:, j]|)",
    "forward_dynamics": "|M qdd + b - tau|_j, b the bias forces, at the kernel's qdd over the "
    "size of those terms: what the solve solves, not a second solve of an ill-conditioned M",
    "friction": "|error of F_j| / (|viscous dq_j| + |coulomb tanh(dq_j / w_j)|)",
    "pdplus_linear": "|error of tau_j| / the size of the feedback and feed-forward terms",
}
_MEASURE["pdplus_nonlinear"] = _MEASURE["pdplus_linear"]


def _exact_verdict(kernel: str, exact, n: int):
    """True when the exact checks prove the kernel, else a residual or None."""
    if kernel == "friction":
        # printed from the friction model's SymPy expression itself: exact whatever the size of
        # the closed form, which it does not use
        return True
    if exact.skipped is not None:
        return None
    r = exact.results
    if kernel == "forward_dynamics":
        parts = [r.get("mass_matrix"), r.get("bias")]
        bad = next((p for p in parts if p is not True), None)
        if bad is not None:
            return bad
        return lemmas.ldl_solve_holds(n)
    key = {"pdplus_linear": "feedforward", "pdplus_nonlinear": "feedforward"}.get(kernel, kernel)
    return r.get(key)


_EXACT_HOW = {
    "mass_matrix": "The CRBA, run on exact trig polynomials with the chain's exact constants, "
    "equals the closed-form M of the kinetic energy, in normal form.",
    "coriolis_matrix": "The Christoffel-consistent Newton-Euler passes (one per column), run "
    "on exact trig polynomials, equal the closed-form C built from the Christoffel symbols of "
    "M by eq. (2)-(3), in normal form.",
    "gravity": "The Newton-Euler pass at rest, run on exact trig polynomials, equals the "
    "gradient of the potential energy, in normal form.",
    "forward_dynamics": "The kernel solves M x = tau - b by LDL^T with M from the CRBA and "
    "b = C dq + G from one Newton-Euler pass; both equal the closed form exactly (on exact "
    "trig polynomials), and the LDL^T solve is proven exact for every symmetric matrix with "
    "nonzero pivots (M > 0 gives them) by its recurrences.",
    "pdplus_linear": "The feedback is the law's SymPy expression itself; the feed-forward "
    "Newton-Euler pass with dq_d as reference velocity, run on exact trig polynomials, equals "
    "the closed form M ddq_d + C(q, dq) dq_d + G, in normal form.",
}
_EXACT_HOW["pdplus_nonlinear"] = _EXACT_HOW["pdplus_linear"]
_EXACT_HOW["friction"] = (
    "The kernel is the friction model's SymPy expression itself, F_i(dq_i) = viscous_i dq_i + "
    "coulomb_i tanh(dq_i / coulomb_velocity_i), translated term by term (as the laws' "
    "feedback is)."
)
# what each kernel's floating-point values are compared with at the seeded states
_ENERGY = (
    "an independent evaluation of the energy-based model (forward kinematics, COM Jacobians, "
    "automatic differentiation; no CRBA or Newton-Euler)"
)
_SAMPLED_REFERENCE = {
    "friction": "the friction model F_i(dq_i) = viscous_i dq_i + coulomb_i tanh(dq_i / "
    "coulomb_velocity_i) evaluated in NumPy from the spec's drive values (no generated code)",
}
_FRICTION_HOW = {
    "forward_dynamics": " The friction F(dq) is subtracted as the friction kernel computes it.",
    "pdplus_linear": " F(dq_d) is added as the friction kernel computes it.",
}
_FRICTION_HOW["pdplus_nonlinear"] = _FRICTION_HOW["pdplus_linear"]


def _kernel_fields(id_, claim, latex, equation):
    return lambda laws: dict(id=id_, claim=claim, claim_latex=latex, equation=equation)


_KERNEL_CLAIMS = {
    "mass_matrix": _kernel_fields(
        "kernel-mass_matrix",
        "the generated mass_matrix computes M(q) of the kinetic energy",
        r"$\mathtt{mass\_matrix}(q) = M(q)$",
        "eq. (1)",
    ),
    "coriolis_matrix": _kernel_fields(
        "C-christoffel",
        "the generated coriolis_matrix is C(q, dq) built from the Christoffel symbols of M",
        r"$c_{kj} = \sum_i c_{ijk}\dot q_i,\ "
        r"c_{ijk} = \tfrac12(\partial_i m_{kj} + \partial_j m_{ki} - \partial_k m_{ij})$",
        "eq. (2)-(3)",
    ),
    "gravity": _kernel_fields(
        "kernel-gravity",
        "the generated gravity computes G(q) = dP/dq of the potential energy",
        r"$\mathtt{gravity}(q) = \partial P/\partial q$",
        "eq. (1)",
    ),
    "friction": _kernel_fields(
        "kernel-friction",
        "the generated friction computes F(dq) = viscous dq + coulomb tanh(dq / coulomb_velocity)",
        r"$F_i(\dot q_i) = b_i\dot q_i + c_i\tanh(\dot q_i / w_i)$",
        "the joints' friction",
    ),
    "forward_dynamics": lambda laws: dict(
        id="kernel-forward_dynamics",
        claim="the generated forward_dynamics computes M(q)^-1 (tau - C(q, dq) dq - G(q)"
        + (" - F(dq)" if laws.model.chain.has_friction else "")
        + ")",
        claim_latex=r"$\ddot q = M^{-1}(\tau - C\dot q - G"
        + (r" - F(\dot q)" if laws.model.chain.has_friction else "")
        + ")$",
        equation="eq. (1)",
    ),
}


def _law_claim(name: str):
    def fields(laws: ControlLaws) -> dict:
        friction = laws.friction_feedforward
        return dict(
            id=f"kernel-pdplus_{name}",
            claim=f"the generated pdplus_{name} computes the {name} law: its feedback plus "
            "M(q) ddq_d + C(q, dq) dq_d + G(q)" + (" + F(dq_d)" if friction else ""),
            claim_latex=r"$\tau = -K_p(e)e - K_v\dot e + M\ddot q_d + C(q,\dot q)\dot q_d + G"
            + (r" + F(\dot q_d)" if friction else "")
            + "$",
            equation="eq. (5), (27)" if name == "linear" else "eq. (6), (28)-(29)",
        )

    return fields


for _law in ("linear", "nonlinear"):
    _KERNEL_CLAIMS[f"pdplus_{_law}"] = _law_claim(_law)


# --- the control laws, section 2.3 and 3 -----------------------------------------------------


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


def closed_loop(laws: ControlLaws, law: ControlLaw, generic, names) -> Obligation:
    """Model (1) with tau of the law gives M de' = -Kp(e) e - Kv de - C de, eq. (12)."""
    residual = lemmas.closed_loop_residual(
        generic,
        law.kp_matrix,
        law.kv_matrix,
        laws.error,
        laws.error_rate,
        sp.Matrix(laws.symbols.ddq_d),
        friction=_friction(laws),
    )
    claim, latex, detail = _friction_text(laws)
    return _generic_identity(
        residual,
        names,
        id=f"closed-loop-{law.name}",
        claim=f"{law.name} law: closed loop M de'' = -Kp(e) e - Kv de' - C(q, dq) de'{claim}",
        claim_latex=r"$M\ddot e = -K_p(e)e - K_v\dot e - C(q,\dot q)\dot e" + latex + "$",
        equation=f"eq. (12) with {law.equation}",
        detail="M ddq from (1) with tau of the law, minus M ddq_d, against the right side of "
        "(12); e = q - q_d, de = dq - dq_d; for every M, C, G (undefined functions), so for this "
        "robot's through kernel-pdplus_" + law.name + "." + detail + " " + _law_fields(law),
    )


def friction_dissipative(laws: ControlLaws) -> Obligation:
    """de^T (F(dq) - F(dq_d)) >= 0: friction only takes energy out of the closed loop."""
    chain = laws.model.chain
    feedforward = laws.friction_feedforward
    fields = dict(
        id="friction-dissipative",
        claim=(
            "friction takes energy out of the closed loop: de^T (F(dq) - F(dq_d)) >= 0, so "
            "V' <= -de^T Kv de"
            if feedforward
            else "uncompensated friction takes energy out of the loop: de^T F(dq) >= 0, so "
            "V' <= -de^T Kv de"
        ),
        claim_latex=(
            r"$\dot e^\top (F(\dot q) - F(\dot q_d)) \ge 0$"
            if feedforward
            else r"$\dot e^\top F(\dot q) \ge 0$"
        ),
        equation="lyapunov-* with the joints' friction",
    )
    x = sp.Symbol("x", real=True)
    shown, failing = [], []
    for i, joint in enumerate(chain.joints):
        if not joint.has_friction:
            continue
        b, c, width = joint.viscous, joint.coulomb, joint.coulomb_velocity
        slope = sp.diff(sp.sympify(joint.friction(x)), x)
        expected = b + c / width * (1 - sp.tanh(x / width) ** 2)
        signs = [v.xreplace(laws.spec.numeric_parameters) for v in (b, c, width)]
        known = all(v.is_number for v in signs) and signs[0] >= 0 and signs[1] >= 0
        if sp.simplify(slope - expected) != 0 or not (known and signs[2] > 0):
            failing.append(f"joint {i + 1}")
        shown.append(f"F_{i + 1}(x) = {sp.sstr(b)} x + {sp.sstr(c)} tanh(x / {sp.sstr(width)})")
    lemma = (
        "Each F_i(x) = b_i x + c_i tanh(x / w_i) with b_i >= 0, c_i >= 0, w_i > 0 is "
        "non-decreasing: F_i'(x) = b_i + (c_i / w_i)(1 - tanh^2(x / w_i)) >= 0, checked "
        "symbolically, since |tanh| < 1. Friction here: " + "; ".join(shown) + "."
    )
    if failing:
        return Obligation(
            method=LEMMA,
            status=NOT_PROVEN,
            detail=lemma + " Not confirmed for " + ", ".join(failing) + " (a coefficient "
            "without a numeric value, or a derivative of another form).",
            **fields,
        )
    if feedforward:
        return Obligation(
            method=LEMMA,
            status=PROVEN,
            detail=lemma + " So (x - y)(F_i(x) - F_i(y)) >= 0 for all x, y (mean value "
            "theorem), and de^T (F(dq) - F(dq_d)) = sum_i (dq_i - dq_d,i)(F_i(dq_i) - "
            "F_i(dq_d,i)) >= 0: with lyapunov-*, V' = -de^T Kv de - de^T (F(dq) - F(dq_d)) <= "
            "-de^T Kv de, the paper's conclusion. (Viscous friction alone gives exactly "
            "V' = -de^T (Kv + B) de.)",
            **fields,
        )
    return Obligation(
        method=LEMMA,
        status=NOT_PROVEN,
        detail=lemma + " Without friction feed-forward V' = -de^T Kv de - de^T F(dq). F_i(0) = 0 "
        "and F_i non-decreasing give dq^T F(dq) >= 0, so V' <= -de^T Kv de holds for "
        "regulation (dq_d = 0, where de = dq). For tracking, de^T F(dq) = de^T F(de + dq_d) "
        "takes either sign (viscous: de^T B de + de^T B dq_d), so V' <= -de^T Kv de is NOT "
        "proven; set controller.friction_feedforward: true (the default) to compensate it.",
        **fields,
    )


def lyapunov(
    laws: ControlLaws, law: ControlLaw, result: shapes.ShapeIntegral, generic, names
) -> Obligation:
    """V = 1/2 de^T M de + sum int_0^{e_i} s k_p,i(s) ds has V' = -de^T Kv de along the loop."""
    friction = _friction(laws)
    residual = lemmas.lyapunov_residual(
        generic, law.kp_matrix, law.kv_matrix, laws.error, laws.error_rate, friction=friction
    )
    claim, latex, detail = _friction_text(laws)
    extra = f" - de^T ({claim[4:-1]})" if claim.startswith(" - (") else (
        " - de^T F(dq)" if claim else ""
    )  # fmt: skip
    extra_latex = (
        r" - \dot e^\top(" + latex[4:-1] + ")"
        if latex.startswith(" - (")
        else (r" - \dot e^\top F(\dot q)" if latex else "")
    )
    fields = dict(
        id=f"lyapunov-{law.name}",
        claim=f"{law.name} law: V' = -de^T Kv de{extra} along the closed loop, "
        "V = 1/2 de^T M de + int_0^e s^T Kp(s) ds",
        claim_latex=r"$V = \tfrac12\dot e^\top M\dot e + \int_0^{e}\delta^\top K_p(\delta)\,"
        r"d\delta,\quad \dot V = -\dot e^\top K_v\,\dot e" + extra_latex + "$",
        equation="eq. (13)-(18), tracking form (e, de in place of q~, dq)",
    )
    base = (
        "V' by the chain rule along the closed loop (12), for every q, dq, q_d, dq_d, ddq_d "
        f"and every positive gain, with the law's own Kp(e) and Kv; residual V' + de^T Kv de"
        f"{extra.replace(' - ', ' + ', 1)}. "
        + GENERIC.format(n=generic.n)
        + detail
        + (" The sign of the friction term: friction-dissipative." if friction else "")
        + " "
    )
    if residual != 0:
        shown = printed(residual, names)
        return Obligation(
            method=EXACT,
            status=REFUTED,
            residual=shown.text,
            residual_latex=shown.latex,
            detail=base + _law_fields(law),
            **fields,
        )
    if not result.derivative_checked:
        return Obligation(
            method=EXACT,
            status=NOT_PROVEN,
            **fields,
            detail=base + "The identity holds given d/de_i of the integral term, "
            "which was not confirmed (see integral-term).",
        )
    return Obligation(method=EXACT, status=PROVEN, detail=base + _law_fields(law), **fields)


def _law_fields(law: ControlLaw) -> str:
    if law.gains is None:
        return "The spec gives no gains for this law; every positive gain is covered."
    g = law.gains

    def listed(values):
        return "(" + ", ".join(map(sp.sstr, values)) + ")"

    text = f"Spec values: kp = {listed(g.kp)}, kv = {listed(g.kv)}"
    if law.name == "nonlinear":
        text += f", alpha = {listed(g.alpha)}, beta = {listed(g.beta)}"
    return text + "; proven for every positive value."


def kp_structure(laws: ControlLaws, law: ControlLaw) -> Obligation:
    """Kp(e) = diag(k_p,i(e_i)), eq. (7): diagonal, entry i a positive function of e_i alone."""
    sym = laws.symbols
    kp = law.kp_matrix
    n = kp.rows
    problems = [
        f"({i + 1},{j + 1}) = {kp[i, j]}"
        for i in range(n)
        for j in range(n)
        if i != j and kp[i, j] != 0
    ]
    x = sp.Symbol("x", real=True)
    for i in range(n):
        entry = kp[i, i].xreplace({laws.model.q[i]: x + sym.q_d[i]})
        others = (
            {laws.model.q[j] for j in range(n)} | set(sym.q_d) | set(laws.model.dq) | set(sym.dq_d)
        )
        if entry.free_symbols & others:
            problems.append(f"k_p,{i + 1} depends on more than e_{i + 1}")
    verdict = shapes.positive(law.kp_shape)
    status = REFUTED if problems or verdict.status == REFUTED else verdict.status
    return Obligation(
        id=f"Kp-structure-{law.name}",
        claim=f"{law.name} law: Kp(e) = diag(k_p,i(e_i)) with every k_p,i > 0",
        claim_latex=r"$K_p(e) = \mathrm{diag}(k_{p,i}(e_i)),\ k_{p,i} > 0$",
        equation="eq. (7)",
        method=BOUND,
        status=status,
        residual="; ".join(problems + ([verdict.reason] if verdict.status == REFUTED else []))
        or None,
        detail=f"Shape '{law.kp_shape.name}': {verdict.reason}.",
    )


def lemma1(shape: GainShape, result: shapes.ShapeIntegral) -> Obligation:
    verdict = shapes.lemma1(shape, result)
    closed = (
        f"F(x) = {sp.sstr(result.positive_branch.xreplace({shapes.U: sp.Symbol('|x|')}))}"
        if result.even
        else f"F(u) = {sp.sstr(result.positive_branch)} at x = u > 0 and "
        f"{sp.sstr(result.negative_branch)} at x = -u < 0"
    )
    return Obligation(
        id=f"lemma1-{shape.name}",
        claim=f"gain shape '{shape.name}': int_0^x s k(s) ds > 0 for x != 0 and -> oo as |x| -> oo",
        claim_latex=r"$F(x) = \int_0^x \sigma k(\sigma)\,d\sigma > 0\ (x \ne 0),\ "
        r"F(x) \to \infty\ (|x| \to \infty)$",
        equation="Lemma 1, eq. (10)-(11)",
        method=BOUND,
        status=verdict.status,
        residual=verdict.reason if verdict.status == REFUTED else None,
        detail=f"Shape: {shape.description}; for every K > 0, a > 0. Closed form: "
        f"{closed}. {verdict.reason}.",
    )


def _integral_terms(
    laws: ControlLaws, law: ControlLaw, result: shapes.ShapeIntegral
) -> list[sp.Expr]:
    sym = laws.symbols
    return [result.at(laws.error[i], sym.kp[i], sym.alpha[i]) for i in range(laws.model.ndof)]


def integral_term(
    laws: ControlLaws, law: ControlLaw, result: shapes.ShapeIntegral, names
) -> Obligation:
    """The integral of eq. (14) in closed form, and that its e_i-derivative is e_i k_p,i(e_i)."""
    terms = _integral_terms(laws, law, result)
    shown = printed(sp.Add(*terms), names)
    status = PROVEN if result.derivative_checked else NOT_PROVEN
    return Obligation(
        id=f"integral-term-{law.name}",
        claim=f"{law.name} law: int_0^e s^T Kp(s) ds in closed form, with d/de_i = e_i k_p,i(e_i)",
        claim_latex=r"$\frac{\partial}{\partial e_i}\int_0^{e}\delta^\top K_p(\delta)\,d\delta"
        r" = e_i k_{p,i}(e_i)$",
        equation="eq. (13)-(14)",
        method=EXACT,
        status=status,
        detail=f"Sum over joints: {shown.text}. Derivative checked exactly on each "
        "half-line (e_i > 0 and e_i < 0; the integral is C^1 at 0).",
        residual=None if result.derivative_checked else "derivative does not simplify to e k(e)",
    )


def kv_positive_definite(law: ControlLaw) -> Obligation:
    kv = law.kv_matrix
    n = kv.rows
    off = [f"({i + 1},{j + 1})" for i in range(n) for j in range(n) if i != j and kv[i, j] != 0]
    verdict = shapes.positive(law.kv_shape)
    if off:
        status, residual = REFUTED, "Kv is not diagonal: " + ", ".join(off)
    else:
        status = verdict.status
        residual = verdict.reason if status == REFUTED else None
    argument = "de" if law.kv_argument == "de" else "e"
    return Obligation(
        id=f"Kv-positive-definite-{law.name}",
        claim=f"{law.name} law: Kv({argument}) is symmetric positive definite",
        claim_latex=r"$K_v(\cdot) = K_v(\cdot)^\top \succ 0$",
        equation="eq. (8)",
        method=BOUND,
        status=status,
        residual=residual,
        detail=f"Kv = diag(k_v,i), shape '{law.kv_shape.name}' of {argument}_i: "
        f"{verdict.reason}. A diagonal matrix with positive entries is symmetric "
        "positive definite.",
    )


def kv_lower_bound(law: ControlLaw) -> Obligation:
    bound = shapes.lower_bound(law.kv_shape)
    argument = "de_i" if law.kv_argument == "de" else "e_i"
    fields = dict(
        id=f"Kv-lower-bound-{law.name}",
        equation="eq. (8), (29)",
        method=BOUND,
        status=PROVEN if bound.bounded_away is not None else NOT_PROVEN,
    )
    if bound.bounded_away:
        return Obligation(
            claim=f"{law.name} law: Kv is bounded away from zero (Kv >= min_i inf k_v,i I > 0)",
            claim_latex=r"$K_v(\cdot) \succeq \underline{k}_v I \succ 0$",
            **fields,
            detail=f"{bound.reason}. V' = -de^T Kv de <= -min_i inf k_v,i |de|^2: a "
            "uniform dissipation bound.",
        )
    if bound.bounded_away is False:
        return Obligation(
            claim=f"{law.name} law: Kv is not bounded away from zero: "
            f"k_v,i -> 0 as |{argument}| -> oo",
            claim_latex=r"$\inf K_v(\cdot) = 0$: not bounded away from zero",
            **fields,
            detail=f"{bound.reason}. V' = -de^T Kv de is still negative definite in de "
            "(every k_v,i > 0), but there is no uniform bound V' <= -c |de|^2: "
            "dissipation weakens at large errors, so arguments that need a uniform "
            "bound (exponential rates, Matrosov-type conditions) do not follow from "
            "this report.",
        )
    return Obligation(
        claim=f"{law.name} law: whether Kv is bounded away from zero",
        claim_latex=r"$\inf K_v(\cdot) > 0$?",
        **fields,
        detail=bound.reason,
    )


def feedback_bound(laws: ControlLaws, law: ControlLaw) -> Obligation:
    """sup |-Kp(e) e - Kv de| per joint: the paper's saturation claim (abstract, section 2.3)."""
    p = shapes.feedback_supremum(law.kp_shape)
    if law.kv_argument == "de":
        v = shapes.feedback_supremum(law.kv_shape)
    else:
        v = shapes.Supremum(
            False, None, False, "B_v depends on e (eq. 28), so |k_v(e) de| -> oo as |de| -> oo"
        )
    fields = dict(
        id=f"feedback-bound-{law.name}", equation="abstract, section 2.3, eq. (29)", method=BOUND
    )
    reasons = f"Proportional term: {p.reason}. Derivative term: {v.reason}."
    if p.bounded is False or v.bounded is False:
        return Obligation(
            claim=f"{law.name} feedback torque is unbounded: no saturation guarantee",
            claim_latex=r"$\sup |{-K_p(e)e - K_v\dot e}| = \infty$",
            status=PROVEN,
            detail=f"Proven by exhibiting growth. {reasons}",
            **fields,
        )
    if p.bounded and v.bounded:
        sym = laws.symbols
        per_joint = [sym.kp[i] * p.value + sym.kv[i] * v.value for i in range(laws.model.ndof)]
        text = ", ".join(sp.sstr(b) for b in per_joint)
        numbers = ""
        if law.gains is not None:
            values = {
                **dict(zip(sym.kp, law.gains.kp, strict=True)),
                **dict(zip(sym.kv, law.gains.kv, strict=True)),
            }
            numbers = (
                " With the spec's gains: "
                + ", ".join(
                    f"joint {i + 1}: {sp.sstr(b.xreplace(values))}" for i, b in enumerate(per_joint)
                )
                + "."
            )
        return Obligation(
            claim=f"{law.name} feedback torque is bounded: |tau_fb,i| < {text} "
            "(supremum, not attained)",
            claim_latex=r"$|(-K_p(e)e - K_v\dot e)_i| < k_{p,i} + k_{v,i}$"
            if all(x == 1 for x in (p.value, v.value))
            else r"$|(-K_p(e)e - K_v\dot e)_i|$ bounded",
            status=PROVEN,
            detail=f"{reasons} e and de are independent, so the per-joint supremum is "
            f"the sum.{numbers} This bounds the feedback only: the feedforward "
            "M ddq_d + C(q, dq) dq_d + G is not bounded by it"
            + (" (see finding paper-saturation)." if laws.spec.paper_findings else "."),
            **fields,
        )
    return Obligation(
        claim=f"{law.name} feedback torque: whether it is bounded",
        status=NOT_PROVEN,
        claim_latex=r"$\sup |{-K_p(e)e - K_v\dot e}| < \infty$?",
        detail=reasons,
        **fields,
    )
