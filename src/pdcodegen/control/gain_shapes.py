"""The gain shapes of the laws, eq. (7)-(8), (28)-(29): the spec's table, used by the laws.

A shape is data a spec may name (or define: `gain_shapes:`), so the table lives with the spec
(`spec.gain_shapes`, which imports no later stage); the laws read it from here.
"""

from __future__ import annotations

from ..spec.gain_shapes import GAIN_SHAPES, GainShape

__all__ = ["GAIN_SHAPES", "GainShape"]
