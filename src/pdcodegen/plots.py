"""Figures of a simulated scenario, one per figure group of the paper (Figures 2-4, 6-11, 12-17).

Each figure has one panel per joint, axes labelled with units, and a legend; PNGs carry no
software/version metadata so the same run gives the same bytes.
"""

from __future__ import annotations

import io
import math

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .simulate import SETTLING_THRESHOLD, SimulationResult  # noqa: E402

FIGURES = ("position", "velocity", "error", "error_log", "torque", "lyapunov")


def _unit(joint_type: str, derivative: int) -> str:
    base = "rad" if joint_type == "revolute" else "m"
    return base if derivative == 0 else f"{base}/s"


def _panels(n: int):
    cols = 1 if n == 1 else 2
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(
        rows, cols, figsize=(6.4 * cols, 2.8 * rows + 0.6), squeeze=False, sharex=True
    )
    for k in range(n, rows * cols):
        axes[k // cols][k % cols].set_visible(False)
    return fig, [axes[k // cols][k % cols] for k in range(n)]


def _to_png(fig) -> bytes:
    buffer = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buffer, format="png", dpi=110, metadata={"Software": None})
    plt.close(fig)
    return buffer.getvalue()


def scenario_figures(result: SimulationResult, joint_types: tuple[str, ...]) -> dict[str, bytes]:
    """PNG bytes per figure name; the Python (continuous) run is drawn, the C run dashed."""
    runs = result.runs
    ref = runs.get("python") or runs["c"]
    title = f"{result.name}, {result.controller} PD+"
    n = len(result.joint_names)
    out = {}

    for figure, value, desired, label, derivative in (
        ("position", "q", "q_d", "position", 0),
        ("velocity", "dq", "dq_d", "velocity", 1),
    ):
        fig, axes = _panels(n)
        for i, ax in enumerate(axes):
            ax.plot(ref.t, getattr(ref, desired)[:, i], "k--", lw=1.2, label="desired")
            ax.plot(ref.t, getattr(ref, value)[:, i], "C0", lw=1.2, label=f"actual ({ref.path})")
            if "c" in runs and ref.path != "c":
                ax.plot(
                    runs["c"].t,
                    getattr(runs["c"], value)[:, i],
                    "C1:",
                    lw=1.0,
                    label="actual (C, 1 kHz RK4)",
                )
            ax.set_title(f"joint {i + 1} ({result.joint_names[i]})")
            ax.set_ylabel(f"{label} [{_unit(joint_types[i], derivative)}]")
            ax.grid(alpha=0.3)
            ax.legend(loc="upper right", fontsize=8)
        for ax in axes[-2:] if n > 1 else axes:
            ax.set_xlabel("time [s]")
        fig.suptitle(f"{title}: {label} tracking")
        out[figure] = _to_png(fig)

    fig, axes = _panels(n)
    for i, ax in enumerate(axes):
        ax.plot(ref.t, ref.e[:, i], "C3", lw=1.2, label="e = q - q_d")
        ax.axhline(SETTLING_THRESHOLD, color="grey", lw=0.8, ls=":")
        ax.axhline(
            -SETTLING_THRESHOLD, color="grey", lw=0.8, ls=":", label=f"±{SETTLING_THRESHOLD:g}"
        )
        settle = result.metrics["joints"][i]["settling_time"]
        ax.axvline(settle, color="C2", lw=1.0, ls="--", label=f"settled at {settle:.2f} s")
        ax.set_title(f"joint {i + 1} ({result.joint_names[i]})")
        ax.set_ylabel(f"tracking error [{_unit(joint_types[i], 0)}]")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    for ax in axes[-2:] if n > 1 else axes:
        ax.set_xlabel("time [s]")
    fig.suptitle(f"{title}: tracking error")
    out["error"] = _to_png(fig)

    # the same errors on a log scale, where convergence below the threshold is visible
    fig, axes = _panels(n)
    for i, ax in enumerate(axes):
        floor = 1e-16
        ax.semilogy(
            ref.t, np.maximum(np.abs(ref.e[:, i]), floor), "C3", lw=1.2, label=f"|e| ({ref.path})"
        )
        if "c" in runs and ref.path != "c":
            ax.semilogy(
                runs["c"].t,
                np.maximum(np.abs(runs["c"].e[:, i]), floor),
                "C1:",
                lw=1.0,
                label="|e| (C, zero-order hold)",
            )
        ax.axhline(
            SETTLING_THRESHOLD, color="grey", lw=0.8, ls=":", label=f"{SETTLING_THRESHOLD:g}"
        )
        ax.set_title(f"joint {i + 1} ({result.joint_names[i]})")
        ax.set_ylabel(f"|tracking error| [{_unit(joint_types[i], 0)}]")
        ax.grid(alpha=0.3, which="both")
        ax.legend(loc="upper right", fontsize=8)
    for ax in axes[-2:] if n > 1 else axes:
        ax.set_xlabel("time [s]")
    fig.suptitle(f"{title}: tracking error, log scale")
    out["error_log"] = _to_png(fig)

    fig, axes = _panels(n)
    for i, ax in enumerate(axes):
        force = "N·m" if joint_types[i] == "revolute" else "N"
        ax.plot(ref.t, ref.tau[:, i], "C0", lw=1.2, label="total torque τ")
        ax.plot(ref.t, ref.feedback[:, i], "C3", lw=1.0, label="feedback -Kp e - Kv ė")
        ax.set_title(f"joint {i + 1} ({result.joint_names[i]})")
        ax.set_ylabel(f"torque [{force}]")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    for ax in axes[-2:] if n > 1 else axes:
        ax.set_xlabel("time [s]")
    fig.suptitle(f"{title}: joint torques")
    out["torque"] = _to_png(fig)

    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    ax.semilogy(ref.t, ref.lyapunov, "C4", lw=1.4, label=f"V(t) ({ref.path})")
    if "c" in runs and ref.path != "c":
        ax.semilogy(runs["c"].t, runs["c"].lyapunov, "C1:", lw=1.0, label="V(t) (C, 1 kHz RK4)")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("Lyapunov function V [J]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(loc="upper right", fontsize=8)
    verdict = "never increases" if result.metrics["lyapunov_nonincreasing"] else "INCREASES"
    ax.set_title(f"{title}: V(t) {verdict}")
    out["lyapunov"] = _to_png(fig)
    return out
