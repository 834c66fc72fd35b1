"""Forward kinematics and centre-of-mass Jacobians of a `Chain`, as exact trig polynomials.

Frame of joint i = frame of joint i-1 . placement_i . motion_i (see `chain`); the COM and the
centroidal inertia of body i are given in that moving frame. This is the closed-form side of
the derivation (the kinetic and potential energies of eq. 1 are built from it); the recursive
kernels (`recursive`) walk the same chain.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .chain import Chain
from .trigpoly import TrigRing, TrigVariables


@dataclass(frozen=True)
class LinkKinematics:
    """Where link i is, in the base frame, as polynomials in the trig variables."""

    frame: sp.Matrix  # 4x4 homogeneous transform of the link frame
    com_position: sp.Matrix  # 3x1
    com_jacobian: sp.Matrix  # 3xn, d com / d q
    angular_jacobian: sp.Matrix  # 3xn, omega = J_w dq
    inertia_world: sp.Matrix  # centroidal inertia rotated into the base frame


@dataclass(frozen=True)
class RingLink:
    """`LinkKinematics` with `TrigRing` elements (nested lists): what `dynamics` computes with."""

    frame: list
    com_position: list
    com_jacobian: list
    angular_jacobian: list
    inertia_world: list

    def to_expr(self, tr: TrigRing) -> LinkKinematics:
        def matrix(rows):
            return sp.Matrix([[tr.expr(p) for p in row] for row in rows])

        return LinkKinematics(
            frame=matrix(self.frame),
            com_position=matrix([[p] for p in self.com_position]),
            com_jacobian=matrix(self.com_jacobian),
            angular_jacobian=matrix(self.angular_jacobian),
            inertia_world=matrix(self.inertia_world),
        )


def _matmul(a: list, b: list, tr: TrigRing | None = None) -> list:
    """a b; with `tr`, every product is reduced (and kept within the term budget)."""
    inner = range(len(b))
    if tr is None:
        return [
            [sum((row[k] * b[k][j] for k in inner), row[0] * 0) for j in range(len(b[0]))]
            for row in a
        ]
    return [
        [sum((tr.product(row[k], b[k][j]) for k in inner), tr.zero) for j in range(len(b[0]))]
        for row in a
    ]


def _transpose(a: list) -> list:
    return [list(col) for col in zip(*a, strict=True)]


def chain_inputs(chain: Chain) -> list:
    """Every constant `forward_kinematics_in_ring` and the energies read (for `TrigRing`)."""
    out: list = list(chain.gravity)
    for joint, body in zip(chain.joints, chain.bodies, strict=True):
        out += [*joint.axis, *joint.rotation, *joint.translation, joint.armature]
        out += [x for part in body.parts for x in (part.mass, *part.com, *part.inertia)]
    return out


def variables_of(chain: Chain) -> TrigVariables:
    """The trig variables of a chain: its joints, and the opaque pairs of its constant angles."""
    return TrigVariables.for_joints(
        tuple("revolute" if r else "prismatic" for r in chain.revolute),
        constant_pairs=chain.constants.trig_pairs,
    )


def part_masses(chain: Chain) -> list:
    """The mass of every rigid part, in the order of `forward_kinematics_in_ring`."""
    return [part.mass for body in chain.bodies for part in body.parts]


def forward_kinematics_in_ring(chain: Chain, tr: TrigRing) -> tuple[RingLink, ...]:
    """Link frames, centres of mass and their Jacobians, base to tip, reduced ring elements:
    one per rigid part (`Body.parts`: one per link but for attached payloads)."""
    tv = tr.variables
    n = tv.n
    one, zero, el = tr.one, tr.zero, tr.element

    def transform(rotation, translation):
        return [[*rotation[r], translation[r]] for r in range(3)] + [[zero, zero, zero, one]]

    def reduced(rows):
        return [[tr.reduce(p) for p in row] for row in rows]

    frame = transform([[one, zero, zero], [zero, one, zero], [zero, zero, one]], [zero] * 3)
    axes: list = []  # joint axis in the base frame (for angular Jacobians)
    out = []
    for i, (joint, body) in enumerate(zip(chain.joints, chain.bodies, strict=True)):
        axis = [el(a) for a in joint.axis]
        placement = transform(
            [[el(joint.rotation[r, c]) for c in range(3)] for r in range(3)],
            [el(x) for x in joint.translation],
        )
        frame_joint = reduced(_matmul(frame, placement, tr))
        if tv.revolute[i]:
            c, s = tr.gen(tv.c(i)), tr.gen(tv.s(i))
            # Rodrigues: R = c 1 + s [a]x + (1 - c) a a^T, exact for any unit axis
            skew = [[zero, -axis[2], axis[1]], [axis[2], zero, -axis[0]], [-axis[1], axis[0], zero]]
            rotation = [
                [
                    (c if r == k else zero) + s * skew[r][k] + (one - c) * axis[r] * axis[k]
                    for k in range(3)
                ]
                for r in range(3)
            ]
            motion = transform(reduced(rotation), [zero] * 3)
        else:
            identity = [[one if r == k else zero for k in range(3)] for r in range(3)]
            motion = transform(identity, [a * tr.gen(tv.q[i]) for a in axis])
        link_frame = reduced(_matmul(frame_joint, motion, tr))
        axes.append(
            [
                tr.reduce(sum((frame_joint[r][k] * axis[k] for k in range(3)), zero))
                for r in range(3)
            ]
        )
        jw = [
            [axes[j][r] if j <= i and tv.revolute[j] else zero for j in range(n)] for r in range(3)
        ]
        rot = [row[:3] for row in link_frame[:3]]
        for part in body.parts:
            com_local = [[el(x)] for x in part.com] + [[one]]
            inertia_local = [[el(part.inertia[r, k]) for k in range(3)] for r in range(3)]
            com = [tr.reduce(row[0]) for row in _matmul(link_frame, com_local, tr)[:3]]
            jv = _transpose([[tr.diff(x, j) for x in com] for j in range(n)])
            inertia_world = reduced(_matmul(_matmul(rot, inertia_local, tr), _transpose(rot), tr))
            out.append(RingLink(link_frame, com, jv, jw, inertia_world))
        frame = link_frame
    return tuple(out)
