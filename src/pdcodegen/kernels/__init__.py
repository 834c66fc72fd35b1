"""Kernel stage: the catalogue of what the generated code computes, built once as CasADi Functions.

Between control and {prove, emit}: `build_kernels(laws)` gives a `KernelSet` (the kernels in
emission order and the algorithm chosen for each part); emit prints it as C and Python, prove
checks every kernel's `KernelClaim` against the closed form and an independent energy model.
"""

from __future__ import annotations

from .build import SHAPE_PARAMETER_FLOOR, build_kernels, runtime_port
from .catalogue import PART, PARTS, Part, model_term_part
from .ports import Algorithm, Kernel, KernelClaim, KernelSet, Port, Step
from .sx import SympyToSX

__all__ = [
    "PART",
    "PARTS",
    "SHAPE_PARAMETER_FLOOR",
    "Algorithm",
    "Kernel",
    "KernelClaim",
    "KernelSet",
    "Part",
    "Port",
    "Step",
    "SympyToSX",
    "build_kernels",
    "model_term_part",
    "runtime_port",
]
