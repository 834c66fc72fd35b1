"""Emit stage: the laws and dynamics as firmware C (`<name>.h`, `<name>.c`) and a Python module.

One set of CasADi Functions (the kernel stage, `kernels`) feeds both back ends, so the C and
the Python evaluate the same common-subexpression-eliminated computation.
"""

from __future__ import annotations

from ..control.laws import ControlLaws
from ..kernels import build_kernels
from .c_backend import emit_c
from .python_backend import emit_python


def emit_code(laws: ControlLaws, precision: str = "double", kernels=None) -> dict[str, str]:
    """`{"<name>.h", "<name>.c", "<name>.py"}`: pure and deterministic; precision affects only C.

    `kernels` are the CasADi kernels (`kernels.build_kernels`), built here if not given.
    """
    laws.spec.require_values("code generation")
    kernels = kernels if kernels is not None else build_kernels(laws)
    files = emit_c(laws, kernels, precision)
    files.update(emit_python(laws, kernels))
    return files
