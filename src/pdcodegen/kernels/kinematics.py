"""The tip frame's pose and geometric Jacobian of a `Chain`, written once over any `Algebra`.

Frame of joint i = frame of joint i-1 . placement_i . motion_i (`model.chain`), the tip frame
the last joint's moving frame . `Chain.tip`. Conventions (what the generated
`<name>_forward_kinematics` and `<name>_jacobian` promise, README "Generated API"):

- T: the tip frame in the base frame, 4 x 4 homogeneous, row-major: [R p; 0 0 0 1], R the tip
  frame's axes in base coordinates, p its origin;
- J: geometric, 6 x n, row-major, everything in base coordinates: rows 0-2 the linear velocity
  of the tip frame's origin, rows 3-5 the angular velocity of the tip frame, so
  (v; w) = J dq. Column i of a revolute joint is (z_i x (p - o_i); z_i), of a prismatic one
  (z_i; 0), z_i the joint's axis and o_i its frame's origin, both in the base frame (the
  convention of Pinocchio's LOCAL_WORLD_ALIGNED frame Jacobian).

The kernels run this on CasADi SX; the proof stage runs it on exact trig polynomials and
compares it with the product of the joint transforms and with the derivative of that product.
"""

from __future__ import annotations

from numbers import Integral

from ..model.recursive import Algebra, add, add3, cross, dot, mat_vec, mul, neg, scale3, sub

_IDENTITY = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]


def _product(a: list, b: list) -> list:
    return [[dot(row, [b[k][c] for k in range(3)]) for c in range(3)] for row in a]


def _rotation(axis: list, c, s) -> list:
    """The rotation by the angle with cos c and sin s about the unit `axis`: about a coordinate
    axis (+-e_k, integers) four entries, otherwise Rodrigues c 1 + s [a]x + (1 - c) a a^T."""
    nonzero = [k for k, a in enumerate(axis) if not (isinstance(a, Integral) and a == 0)]
    if len(nonzero) == 1 and isinstance(axis[nonzero[0]], Integral):
        k = nonzero[0]
        s = s if axis[k] == 1 else neg(s)
        i, j = (k + 1) % 3, (k + 2) % 3
        out = [[1 if r == col else 0 for col in range(3)] for r in range(3)]
        out[i][i], out[i][j], out[j][i], out[j][j] = c, neg(s), s, c
        return out
    skew = [[0, neg(axis[2]), axis[1]], [axis[2], 0, neg(axis[0])], [neg(axis[1]), axis[0], 0]]
    versine = sub(1, c)
    return [
        [
            add(add(c if r == k else 0, mul(s, skew[r][k])), mul(versine, mul(axis[r], axis[k])))
            for k in range(3)
        ]
        for r in range(3)
    ]


def tip_pose(alg: Algebra) -> tuple[list, list, list]:
    """(R, p, columns): the tip frame's rotation (3 x 3 rows) and origin in the base frame,
    and the Jacobian's columns, each (linear 3, angular 3), in the base frame."""
    chain = alg.chain
    rotation, origin = [row[:] for row in _IDENTITY], [0, 0, 0]
    joints = []  # (revolute, axis in the base frame, frame origin in the base frame)
    for i, joint in enumerate(chain.joints):
        placement = [[alg.number(joint.rotation[r, c]) for c in range(3)] for r in range(3)]
        origin = alg.settle(
            add3(origin, mat_vec(rotation, [alg.number(x) for x in joint.translation]))
        )
        rotation = alg.settle_matrix(_product(rotation, placement))
        axis = [alg.number(a) for a in joint.axis]
        z = alg.settle(mat_vec(rotation, axis))
        if joint.revolute:
            c, s = alg.cos_sin(i)
            rotation = alg.settle_matrix(_product(rotation, _rotation(axis, c, s)))
        else:
            origin = alg.settle(add3(origin, scale3(alg.coordinate(i), z)))
        joints.append((joint.revolute, z, origin))
    tip_rotation, tip_translation = chain.tip
    tip = alg.settle(add3(origin, mat_vec(rotation, [alg.number(x) for x in tip_translation])))
    rotation = alg.settle_matrix(
        _product(rotation, [[alg.number(tip_rotation[r, c]) for c in range(3)] for r in range(3)])
    )
    columns = []
    for revolute, z, o in joints:
        if revolute:
            lever = [sub(a, b) for a, b in zip(tip, o, strict=True)]
            columns.append((alg.settle(cross(z, lever)), z))
        else:
            columns.append((z, [0, 0, 0]))
    return rotation, tip, columns


def homogeneous(rotation: list, origin: list) -> list:
    """The 4 x 4 transform [R p; 0 0 0 1] as a flat row-major list."""
    return [*rotation[0], origin[0], *rotation[1], origin[1], *rotation[2], origin[2], 0, 0, 0, 1]


def jacobian_rows(columns: list) -> list:
    """The 6 x n Jacobian of `tip_pose`'s columns as a flat row-major list."""
    return [(linear if r < 3 else angular)[r % 3] for r in range(6) for linear, angular in columns]
