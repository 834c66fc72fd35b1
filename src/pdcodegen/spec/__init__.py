"""Stage 1: the robot spec (YAML, URDF, xacro, MJCF), read and validated into plain, exact data.

`reader` is the entry (`load_spec`, `parse_spec`); `model` holds the data it returns.
"""

from .model import (
    JOINT_TYPES,
    KINEMATICS,
    SHAPE_A,
    SHAPE_X,
    TIME,
    AdaptiveSpec,
    ClaimSpec,
    GainSpec,
    LinkSpec,
    PayloadSpec,
    ReferenceSpec,
    ResolvedSpec,
    RobotSpec,
    SimulationSpec,
)
from .reader import load_spec, parse_spec
from .urdf_overlay import lock_option, mjcf_spec, urdf_spec

__all__ = [
    "JOINT_TYPES",
    "KINEMATICS",
    "SHAPE_A",
    "SHAPE_X",
    "TIME",
    "AdaptiveSpec",
    "ClaimSpec",
    "GainSpec",
    "LinkSpec",
    "PayloadSpec",
    "ReferenceSpec",
    "ResolvedSpec",
    "RobotSpec",
    "SimulationSpec",
    "load_spec",
    "lock_option",
    "mjcf_spec",
    "parse_spec",
    "urdf_spec",
]
