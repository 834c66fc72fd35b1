"""Forward kinematics and centre-of-mass Jacobians of a serial chain (planar or standard DH)."""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .spec import LinkSpec, RobotSpec
from .trigpoly import TrigVariables


@dataclass(frozen=True)
class LinkKinematics:
    """Where link i is, in the base frame, as polynomials in the trig variables."""

    frame: sp.Matrix  # 4x4 homogeneous transform of the link frame
    com_position: sp.Matrix  # 3x1
    com_jacobian: sp.Matrix  # 3xn, d com / d q
    angular_jacobian: sp.Matrix  # 3xn, omega = J_w dq
    inertia_world: sp.Matrix  # centroidal inertia rotated into the base frame


def _rot_z(c, s) -> sp.Matrix:
    return sp.Matrix([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])


def _rot_x(c, s) -> sp.Matrix:
    return sp.Matrix([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])


def _trans(x, y, z) -> sp.Matrix:
    return sp.Matrix([[1, 0, 0, x], [0, 1, 0, y], [0, 0, 1, z], [0, 0, 0, 1]])


def _fixed_rot_z(angle) -> sp.Matrix:
    return _rot_z(sp.cos(angle), sp.sin(angle))


def _expand(m: sp.Matrix) -> sp.Matrix:
    return m.applyfunc(sp.expand)


def forward_kinematics(spec_links: tuple[LinkSpec, ...], kinematics: str,
                       tv: TrigVariables) -> tuple[LinkKinematics, ...]:
    """Link frames, centres of mass and their Jacobians, base to tip."""
    n = tv.n
    frame = sp.eye(4)
    axes: list[sp.Matrix] = []  # joint axis in the base frame (for angular Jacobians)
    revolute: list[bool] = []
    out = []
    previous_length = sp.Integer(0)
    for i, link in enumerate(spec_links):
        joint_motion = _rot_z(tv.c(i), tv.s(i)) if tv.revolute[i] else None
        if kinematics == "planar":
            before = _trans(previous_length, 0, 0) * _fixed_rot_z(link.offset)
            frame_joint = _expand(frame * before)  # the joint axis is z of this frame
            motion = joint_motion if joint_motion is not None else _trans(tv.q[i], 0, 0)
            link_frame = _expand(frame_joint * motion)
            axes.append(frame_joint[:3, 2] if tv.revolute[i] else frame_joint[:3, 0])
            previous_length = link.length
            com_local = sp.Matrix([link.com_distance * sp.cos(link.com_angle),
                                   link.com_distance * sp.sin(link.com_angle), 0, 1])
            inertia_local = sp.diag(0, 0, link.inertia_zz)
        else:
            frame_joint = frame  # DH: joint i moves about / along z of frame i-1
            if tv.revolute[i]:
                motion = _fixed_rot_z(link.theta) * joint_motion * _trans(0, 0, link.d)
            else:
                motion = _fixed_rot_z(link.theta) * _trans(0, 0, link.d + tv.q[i])
            motion = motion * _trans(link.a, 0, 0) * _rot_x(sp.cos(link.alpha), sp.sin(link.alpha))
            link_frame = _expand(frame_joint * motion)
            axes.append(frame_joint[:3, 2])
            com_local = sp.Matrix([*link.com, 1])
            inertia_local = link.inertia
        revolute.append(tv.revolute[i])
        link_frame = tv.normal_form(link_frame)
        com = tv.normal_form((link_frame * com_local)[:3, 0])
        jv = sp.Matrix.hstack(*[tv.normal_form(tv.diff(com, j)) for j in range(n)])
        jw = sp.zeros(3, n)
        for j in range(i + 1):
            if revolute[j]:
                jw[:, j] = axes[j]
        rot = link_frame[:3, :3]
        inertia_world = tv.normal_form(rot * inertia_local * rot.T)
        out.append(LinkKinematics(link_frame, com, jv, jw, inertia_world))
        frame = link_frame
    return tuple(out)


def substituted_links(spec: RobotSpec, symbolic: bool) -> tuple[LinkSpec, ...]:
    """The spec's links with parameter values put in (numeric form) or kept as symbols."""
    if symbolic:
        return spec.links
    values = spec.numeric_parameters

    def put(v):
        if v is None:
            return None
        if isinstance(v, tuple):
            return tuple(put(x) for x in v)
        return v.xreplace(values) if values else v

    fields = ("mass", "length", "offset", "com_distance", "com_angle", "inertia_zz", "a", "alpha",
              "d", "theta", "com", "inertia")
    return tuple(
        LinkSpec(name=link.name, joint=link.joint,
                 **{f: put(getattr(link, f)) for f in fields})
        for link in spec.links
    )
