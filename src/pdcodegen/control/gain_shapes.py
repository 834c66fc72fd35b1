"""The gain shapes of the nonlinear PD+ law, as the control and proof stages import them.

Defined in `spec.gain_shapes`: a spec names shapes and defines its own, and the spec stage
imports no later stage. This module keeps the old import path until its importers read
`spec.gain_shapes` directly.
"""

from ..spec.gain_shapes import GAIN_SHAPES, GainShape

__all__ = ["GAIN_SHAPES", "GainShape"]
