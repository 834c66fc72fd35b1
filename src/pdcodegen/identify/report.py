"""identify.md (readable) and identify.json (machine-readable) of an identification.

Text from the spec or the data file (its file name) reaches the Markdown only through the
templating's escaping (`templates/report/identify.md.jinja`); the parameter names and their
expressions are pdcodegen's own (`regressor.Layout.names`, rationals), marked `Code`.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import sympy as sp

from ..safe_text import Code, name, visible
from ..templating import preamble, render
from ..versions import tool_versions

POOR_RELATIVE_STD = 0.10  # relative std above this: listed as poorly identified
POOR_CONDITION = 1e4  # condition number above this: the report warns
UNEVEN_RESIDUALS = 10.0  # largest / smallest residual RMS of the joints above this: warn
ROUND_OFF = 1e-9  # sigma below this times the torque: the data fit exactly (noise-free)

FRAMES = {
    "planar": "frame i is link i's frame of the spec (origin at joint i, x along the link, z the "
    "joint axis): the frame the spec's `com` and `inertia` are given in",
    "dh": "frame i is joint i's moving frame: DH frame i-1 turned by q_i about (or slid along) "
    "its z axis, origin on joint i's axis, NOT the DH link frame i at the link's far end in "
    "which the spec gives `com` and `inertia` (those are moved through link i's fixed part "
    "Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i))",
    "mdh": "frame i is the spec's (Craig's) frame i on joint i's axis, in which the spec gives "
    "`com` and `inertia`",
    "urdf": "frame i is the re-expressed frame of link i whose z axis is joint i's axis "
    "(docs/spec-format.md, URDF: Frames), not the URDF's link frame",
}


def _number(x: float, digits: int = 6) -> str:
    if x is None or not math.isfinite(x):
        return "-"
    return f"{x:.{digits}g}"


def _expression(expr) -> str:
    return sp.sstr(expr) if expr != 0 else "0"


def _rows(ident) -> list[dict]:
    est = ident.estimate
    out = []
    expressions = ident.base.expressions()
    for k, base_name in enumerate(ident.base.base_names):
        value, std = float(est.values[k]), float(est.std[k])
        relative = float(est.relative_std[k])
        spec_value = float(ident.base_spec[k])
        out.append(
            {
                "name": base_name,
                "expression": _expression(expressions[k]),
                "estimate": value,
                "std": std,
                "relative_std": relative if math.isfinite(relative) else None,
                "spec_value": spec_value,
                "difference_in_std": (value - spec_value) / std if std > 0 else None,
            }
        )
    return out


def _unit(revolute: bool) -> str:
    return "N m" if revolute else "N"


def _residuals(ident) -> list[dict]:
    est = ident.estimate
    return [
        {
            "joint": i + 1,
            "unit": _unit(ident.chain.revolute[i]),
            "rms": float(est.residual_rms[i]),
            "max": float(est.residual_max[i]),
            "torque_rms": float(est.torque_rms[i]),
        }
        for i in range(ident.chain.ndof)
    ]


def _warnings(ident, rows: list[dict]) -> list[str]:
    est = ident.estimate
    out = []
    if est.sigma <= ROUND_OFF * float(est.torque_rms.max()):
        # sigma's digits here are rounding noise, different on another CPU: state the bound
        return [
            f"The residual is at round-off level (sigma below {ROUND_OFF:g} of the largest "
            f"torque RMS, {float(est.torque_rms.max()):.3g}): the data fit the model exactly, as "
            "simulated data without noise do; the standard deviations measure round-off, not "
            "noise."
        ]
    if est.condition > POOR_CONDITION:
        out.append(
            f"The column-scaled regressor's condition number is {est.condition:.3g}: some "
            "combination of base parameters is weakly excited by the logged motion; the standard "
            "deviations say which estimates suffer."
        )
    poor = [r["name"] for r in rows
            if r["relative_std"] is None or r["relative_std"] > POOR_RELATIVE_STD]  # fmt: skip
    if poor:
        out.append(
            f"{len(poor)} of {len(rows)} base parameters have a relative standard deviation "
            f"above {POOR_RELATIVE_STD:.0%} (poorly identified, or their value is near 0): "
            + ", ".join(poor)
            + "."
        )
    off = [r["name"] for r in rows
           if r["difference_in_std"] is not None and abs(r["difference_in_std"]) > 3]  # fmt: skip
    if off:
        out.append(
            f"{len(off)} estimates differ from the spec's value by more than 3 standard "
            "deviations (the data disagree with the spec there, or the model misses something "
            "the robot does: friction, armature, a payload): " + ", ".join(off) + "."
        )
    rms = est.residual_rms
    if rms.min() > 0 and rms.max() / rms.min() > UNEVEN_RESIDUALS:
        out.append(
            f"The joints' residual RMS differ by a factor of {rms.max() / rms.min():.3g}: the "
            "standard deviations assume the same noise on every joint's torque, so they are too "
            "small for parameters carried by the noisier joints and too large for the others."
        )
    if ident.acceleration.source != "logged":
        out.append(
            "ddq is a filtered derivative: noise on dq enters the regressor itself (errors in "
            "the variables), which the standard deviations do not account for."
        )
    return out


def _written_view(written) -> dict | None:
    if written is None:
        return None
    return {
        "file": Path(written.path).name,
        "sha256": written.sha256,
        "changed": written.changed,
        "kept": written.kept,
        "adjusted": written.adjusted,
    }


def record(ident, written=None) -> dict:
    """identify.json's content."""
    spec, est, acc = ident.spec, ident.estimate, ident.acceleration
    rows = _rows(ident)
    data = ident.log
    return {
        "generator": {"name": "pdcodegen", "tool_versions": tool_versions()},
        "spec": {
            "file": visible(Path(spec.path).name),
            "name": spec.name,
            "sha256": spec.sha256,
            "kinematics": spec.kinematics,
            "ndof": ident.chain.ndof,
        },
        "data": {
            "file": visible(Path(data.path).name),
            "sha256": data.sha256,
            "rows": data.rows,
            "t_start": float(data.t[0]),
            "t_end": float(data.t[-1]),
            "ddq_logged": data.ddq is not None,
        },
        "acceleration": acc.record(),
        "regression": {
            "model": "M(q) ddq + C(q, dq) dq + G(q) [+ armature ddq + F(dq)] = Y_b(q, dq, dq, "
            "ddq) theta_b",
            "estimator": "ordinary least squares (QR of the stacked base regressor)",
            "covariance": "sigma^2 (W^T W)^-1, sigma^2 = |tau - W theta_b|^2 / (m - r)",
            "samples": est.samples,
            "equations": est.equations,
            "sigma": est.sigma,
            "condition_number": est.condition,
            "condition_number_scaling": "columns of W scaled to unit norm",
        },
        "standard_parameters": {
            "names": list(ident.layout.names),
            "order": "per body m, mx, my, mz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz (Pinocchio's), "
            "then armature Ia, viscous fv, Coulomb fc per joint when identified",
            "frames": FRAMES[spec.kinematics],
            "inertia_about": "the frame's origin (not the centre of mass)",
            "spec_values": [float(x) for x in ident.theta_spec],
        },
        "base_parameters": {
            "count": ident.base.rank,
            "exact": bool(ident.base.exact),
            "rational": bool(ident.base.rational),
            "parameters": rows,
        },
        "covariance": [[float(x) for x in row] for row in est.covariance],
        "residuals": _residuals(ident),
        "written_spec": _written_view(written),
    }


def render_files(ident, written=None) -> dict[str, str]:
    spec, est, acc = ident.spec, ident.estimate, ident.acceleration
    body = record(ident, written)
    rows = body["base_parameters"]["parameters"]
    table = [
        {
            "index": k + 1,
            "name": name(r["name"]),
            "expression": Code(r["expression"]),
            "spec": _number(r["spec_value"]),
            "estimate": _number(r["estimate"]),
            "std": _number(r["std"], 3),
            "relative": "-" if r["relative_std"] is None else f"{100 * r['relative_std']:.3g} %",
            "difference": _number(r["difference_in_std"], 3),
        }
        for k, r in enumerate(rows)
    ]
    residuals = [
        {**r, "rms": _number(r["rms"], 4), "max": _number(r["max"], 4),
         "torque_rms": _number(r["torque_rms"], 4)}
        for r in body["residuals"]
    ]  # fmt: skip
    command = "pdcodegen identify <spec> <data.csv>"
    markdown = preamble(spec, "markdown", command=command) + render(
        "report/identify.md.jinja",
        robot=name(spec.name),
        spec_file=Path(spec.path).name,
        kinematics=spec.kinematics,
        ndof=ident.chain.ndof,
        data_file=Path(ident.log.path).name,
        data_sha256=ident.log.sha256,
        rows=ident.log.rows,
        t_start=_number(float(ident.log.t[0])),
        t_end=_number(float(ident.log.t[-1])),
        rank=ident.base.rank,
        standard=len(ident.layout.names),
        exact=ident.base.exact,
        rational=ident.base.rational,
        drives=_drives(ident.layout),
        samples=est.samples,
        equations=est.equations,
        condition=_number(est.condition, 4),
        sigma=_number(est.sigma, 4),
        acceleration=acc.sentence(),
        logged=acc.source == "logged",
        window=acc.window,
        decimation=acc.decimation,
        table=table,
        residuals=residuals,
        warnings=_warnings(ident, rows),
        frames=Code(FRAMES[spec.kinematics]),
        written=_written_view(written),
    )
    text = json.dumps(body, indent=2, sort_keys=False, allow_nan=False) + "\n"
    return {"identify.md": markdown, "identify.json": text}


def _drives(lay) -> str:
    parts = (["armature"] if lay.armature else []) + (["friction"] if lay.friction else [])
    return " and ".join(parts)


def summary_lines(ident) -> list[str]:
    est = ident.estimate
    worst = int(np.argmax(est.relative_std)) if est.values.size else 0
    return [
        f"{ident.base.rank} base parameters from {est.equations} equations "
        f"({est.samples} samples); condition number {est.condition:.3g}; residual sigma "
        f"{est.sigma:.3g}",
        "residual RMS per joint: " + ", ".join(f"{x:.3g}" for x in est.residual_rms),
        f"largest relative std: {ident.base.base_names[worst]} "
        f"{100 * float(est.relative_std[worst]):.3g} %",
    ]
