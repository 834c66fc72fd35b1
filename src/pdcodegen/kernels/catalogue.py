"""The kernel catalogue, written once: each part the kernels compute and each kernel's claim.

A *part* is one quantity of the model (M, C, G, C dq + G, the inverse-dynamics term): the
recursion that builds it on any algebra (CasADi SX for the code, exact trig polynomials for the
proof), its factored closed-form candidate, and the closed-form reference the exact proof
compares it with. The kernel stage computes each part once, choosing recursion or closed form
by operation count; the proof stage runs the same choice on exact polynomials. A *claim* is what
the report says a generated kernel computes, how that is proven and what its floating-point
values are measured against; `build` attaches one to every kernel it makes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import sympy as sp

from ..model import recursive
from .ports import KernelClaim


@dataclass(frozen=True)
class Part:
    """One part of the model and the three ways to get it.

    `recursion(alg, frames, v)` and `closed(factored, v)` take the rates as lists in their
    algebra (`v["dq"]`, `v["dq_d"]`, `v["ddq_d"]`, `None` for a zero vector) and return a list
    (vectors) or a list of rows (matrices); `reference(laws)` is the closed form, a flat list."""

    name: str
    recursion: Callable
    closed: Callable
    reference: Callable
    matrix: bool = False


def _flat(m: sp.Matrix) -> list:
    return list(m)


PARTS: tuple[Part, ...] = (
    Part(
        "mass_matrix",
        lambda alg, frames, v: recursive.crba(alg, frames),
        lambda fk, v: fk.mass_matrix(),
        lambda laws: _flat(laws.dynamics.mass_matrix),
        matrix=True,
    ),
    Part(
        "coriolis_matrix",
        lambda alg, frames, v: recursive.coriolis_matrix(alg, v["dq"]),
        lambda fk, v: fk.coriolis_matrix(v["dq"]),
        lambda laws: _flat(laws.dynamics.coriolis_matrix),
        matrix=True,
    ),
    Part(
        "gravity",
        lambda alg, frames, v: recursive.gravity(alg, frames),
        lambda fk, v: fk.gravity(),
        lambda laws: _flat(laws.dynamics.gravity_vector),
    ),
    Part(
        "bias",
        lambda alg, frames, v: recursive.passivity_rnea(alg, v["dq"], v["dq"], None, frames=frames),
        lambda fk, v: fk.feedforward(v["dq"], v["dq"], None),
        lambda laws: _flat(laws.inverse_dynamics(None, sp.Matrix(laws.model.dq))),
    ),
    Part(
        # M(q) a + C(q, dq) w + G(q) for symbolic w = dq_d, a = ddq_d: a polynomial identity in
        # them, so it holds for every w and a a law substitutes (computed torque: w = dq)
        "feedforward",
        lambda alg, frames, v: recursive.passivity_rnea(
            alg, v["dq"], v["dq_d"], v["ddq_d"], frames=frames
        ),
        lambda fk, v: fk.feedforward(v["dq"], v["dq_d"], v["ddq_d"]),
        lambda laws: _flat(laws.feedforward()),
    ),
)
PART = {p.name: p for p in PARTS}


def model_term_part(term) -> str:
    """The part a law's inverse-dynamics term is an instance of: G(q) alone is `gravity`,
    anything else the feed-forward pass with the law's rate and acceleration."""
    return "gravity" if term.acceleration is None and term.rate is None else "feedforward"


# --- the claims of the model's kernels, in the report's words ----------------------------------

ENERGY = (
    "an independent evaluation of the energy-based model (forward kinematics, COM Jacobians, "
    "automatic differentiation; no CRBA or Newton-Euler)"
)
KINEMATICS = (
    "an independent evaluation of the product of the joint transforms (Rodrigues' formula in "
    "CasADi; not the kernels' recursion)"
)
_FRICTION_REFERENCE = (
    "the friction model F_i(dq_i) = viscous_i dq_i + coulomb_i tanh(dq_i / coulomb_velocity_i) "
    "evaluated in NumPy from the spec's drive values (no generated code)"
)
LAW_MEASURE = "|error of tau_j| / the size of the feedback and feed-forward terms"


def model_claims(friction: bool) -> dict[str, KernelClaim]:
    """The claims of mass_matrix, coriolis_matrix, gravity, forward_dynamics, the kinematics,
    inverse_dynamics and friction for a robot with (or without) joint friction (armature changes
    no claim: M includes it)."""
    f_minus = " - F(dq)" if friction else ""
    f_plus = " + F(dq)" if friction else ""
    return {
        "mass_matrix": KernelClaim(
            id="kernel-mass_matrix",
            claim="the generated mass_matrix computes M(q) of the kinetic energy",
            claim_latex=r"$\mathtt{mass\_matrix}(q) = M(q)$",
            equation="eq. (1)",
            how="The CRBA, run on exact trig polynomials with the chain's exact constants, "
            "equals the closed-form M of the kinetic energy, in normal form.",
            measure="|error of M_ij| / sqrt(M_ii M_jj)",
            reference=ENERGY,
            parts=("mass_matrix",),
        ),
        "coriolis_matrix": KernelClaim(
            id="C-christoffel",
            claim="the generated coriolis_matrix is C(q, dq) built from the Christoffel "
            "symbols of M",
            claim_latex=r"$c_{kj} = \sum_i c_{ijk}\dot q_i,\ "
            r"c_{ijk} = \tfrac12(\partial_i m_{kj} + \partial_j m_{ki} - \partial_k m_{ij})$",
            equation="eq. (2)-(3)",
            how="The Christoffel-consistent Newton-Euler passes (one per column), run on exact "
            "trig polynomials, equal the closed-form C built from the Christoffel symbols of M "
            "by eq. (2)-(3), in normal form.",
            measure="|error of C_kj| / (sum of |Christoffel terms| + sqrt(M_kk M_jj) |dq|_1)",
            reference=ENERGY,
            parts=("coriolis_matrix",),
        ),
        "gravity": KernelClaim(
            id="kernel-gravity",
            claim="the generated gravity computes G(q) = dP/dq of the potential energy",
            claim_latex=r"$\mathtt{gravity}(q) = \partial P/\partial q$",
            equation="eq. (1)",
            how="The Newton-Euler pass at rest, run on exact trig polynomials, equals the "
            "gradient of the potential energy, in normal form.",
            measure="|error of G_j| / (|g| sum_i m_i |Jv_i[:, j]|)",
            reference=ENERGY,
            parts=("gravity",),
        ),
        "forward_dynamics": KernelClaim(
            id="kernel-forward_dynamics",
            claim=f"the generated forward_dynamics computes M(q)^-1 (tau - C(q, dq) dq - G(q)"
            f"{f_minus})",
            claim_latex=r"$\ddot q = M^{-1}(\tau - C\dot q - G"
            + (r" - F(\dot q)" if friction else "")
            + ")$",
            equation="eq. (1)",
            how="The kernel solves M x = tau - b by LDL^T with M from the CRBA and b = C dq + G "
            "from one Newton-Euler pass; both equal the closed form exactly (on exact trig "
            "polynomials), and the LDL^T solve is proven exact for every symmetric matrix with "
            "nonzero pivots (M > 0 gives them) by its recurrences."
            + (" The friction F(dq) is subtracted as the friction kernel computes it."
               if friction else ""),  # fmt: skip
            measure="|M qdd + b - tau|_j, b the bias forces, at the kernel's qdd over the size "
            "of those terms: what the solve solves, not a second solve of an ill-conditioned M",
            reference=ENERGY,
            parts=("mass_matrix", "bias"),
            solve=True,
        ),
        "forward_kinematics": KernelClaim(
            id="kernel-forward_kinematics",
            claim="the generated forward_kinematics computes the tip frame's pose T(q) in the "
            "base frame",
            claim_latex=r"$\mathtt{forward\_kinematics}(q) = \prod_i P_i\,"
            r"\mathrm{Rot}(a_i, q_i)\;T_{\mathrm{tip}}$",
            equation="the chain's joint transforms",
            how="The kernel's frame recursion, run on exact trig polynomials with the chain's "
            "exact constants, equals the product of the joint transforms (placement, then "
            "Rodrigues' rotation about the axis or a slide along it) and the tip transform, in "
            "normal form.",
            measure="|error of T_ij| / 1 for the rotation, / the chain's reach (sum of its "
            "translations and slides) for the position",
            reference=KINEMATICS,
            parts=("forward_kinematics",),
        ),
        "jacobian": KernelClaim(
            id="kernel-jacobian",
            claim="the generated jacobian is the geometric Jacobian of the tip frame in the "
            "base frame: the derivative of forward_kinematics",
            claim_latex=r"$J_v = \partial p/\partial q,\ "
            r"[J_{\omega,j}]_\times = (\partial R/\partial q_j) R^T$",
            equation="the derivative of the forward kinematics",
            how="The kernel's columns (z_i x (p - o_i); z_i), run on exact trig polynomials, "
            "equal the exact derivative of the product of the joint transforms: its position's "
            "partial derivatives (rows 1-3) and the axial vector of (dR/dq_j) R^T (rows 4-6), "
            "in normal form.",
            measure="|error of J_ij| / the chain's reach (linear rows) or 1 (angular rows)",
            reference="CasADi's automatic derivative of " + KINEMATICS,
            parts=("jacobian",),
        ),
        "inverse_dynamics": KernelClaim(
            id="kernel-inverse_dynamics",
            claim="the generated inverse_dynamics computes M(q) ddq + C(q, dq) dq + G(q)"
            f"{f_plus}",
            claim_latex=r"$\tau = M\ddot q + C\dot q + G"
            + (r" + F(\dot q)" if friction else "")
            + "$",
            equation="eq. (1)",
            how="The feed-forward Newton-Euler pass, run on exact trig polynomials with "
            "symbolic reference velocity and acceleration, equals the closed form "
            "M a + C(q, dq) w + G, in normal form, so also at w = dq, a = ddq."
            + (" The friction F(dq) is added as the friction kernel computes it."
               if friction else ""),  # fmt: skip
            measure="|error of tau_j| / the size of the terms of M ddq + C dq + G"
            + (" + F(dq)" if friction else ""),
            reference=ENERGY,
            parts=("feedforward",),
        ),
        "friction": KernelClaim(
            id="kernel-friction",
            claim="the generated friction computes F(dq) = viscous dq + coulomb tanh(dq / "
            "coulomb_velocity)",
            claim_latex=r"$F_i(\dot q_i) = b_i\dot q_i + c_i\tanh(\dot q_i / w_i)$",
            equation="the joints' friction",
            how="The kernel is the friction model's SymPy expression itself, F_i(dq_i) = "
            "viscous_i dq_i + coulomb_i tanh(dq_i / coulomb_velocity_i), translated term by "
            "term (as the laws' feedback is).",
            measure="|error of F_j| / (|viscous dq_j| + |coulomb tanh(dq_j / w_j)|)",
            reference=_FRICTION_REFERENCE,
            exact_by_construction=True,
        ),
    }


def law_claim(law, friction: bool) -> KernelClaim:
    """The claim of a law's kernel: its feedback printed from SymPy, its inverse-dynamics term
    an instance of one catalogue part (`model_term_part`)."""
    part = model_term_part(law.model_term)
    pass_text = (
        "the Newton-Euler pass at rest equals the gradient of the potential energy"
        if part == "gravity"
        else "the feed-forward Newton-Euler pass, run on exact trig polynomials with symbolic "
        "reference velocity and acceleration, equals the closed form M a + C(q, dq) w + G, in "
        "normal form, so also at the law's a and w"
    )
    how = (
        f"The feedback is the law's SymPy expression itself; {pass_text}."
        if law.feedback_terms
        else f"The law's acceleration and rate are its SymPy expressions themselves; "
        f"{pass_text}."
    )
    if law.model_term.friction_at is not None and friction:
        how += " The friction is added as the friction kernel computes it."
    how = law.texts.kernel_how or how
    return KernelClaim(
        id=f"kernel-{law.function}",
        claim=law.texts.claim,
        claim_latex=law.texts.claim_latex,
        equation=law.texts.equation,
        how=how,
        measure=LAW_MEASURE,
        reference=ENERGY,
        parts=(part,),
        law=law,
    )


def claims(laws) -> dict[str, KernelClaim]:
    """Kernel name -> claim of every kernel `build` makes a claim for, without building it (a
    spec with symbolic parameters gets its algorithms proven, no code)."""
    chain = laws.model.chain
    out = model_claims(chain.has_friction)
    if not chain.has_friction:
        del out["friction"]
    out.update({law.function: law_claim(law, chain.has_friction) for law in laws.laws})
    return out
