"""Seeded random serial MJCF arms, written as MuJoCo users write them.

Each arm: bodies nested under the world with positions, orientations in every MJCF form (quat,
euler in degrees or radians, axisangle, xyaxes, zaxis), one hinge or slide joint per moving body
about an axis in no particular direction and through an offset point, armature and damping,
explicit inertials (diagonal, full tensors, rotated principal frames) or inertia from primitive
geoms, a welded (jointless) body inside the chain and a welded tool after it, and mesh geoms
whose files do not exist next to explicit inertials (the reader must not need them).
"""

from __future__ import annotations

import numpy as np

DIGITS = 6


def _num(x: float) -> str:
    return f"{x:.{DIGITS}g}"


def _vec(values) -> str:
    return " ".join(_num(v) for v in values)


def _orientation(rng: np.random.Generator) -> str:
    form = rng.integers(6)
    if form == 0:
        q = rng.normal(size=4)
        return f'quat="{_vec(q / np.linalg.norm(q))}"'
    if form == 1:
        return f'euler="{_vec(rng.uniform(-180, 180, 3))}"'  # degrees: MJCF's default
    if form == 2:
        return f'axisangle="{_vec(rng.normal(size=3))} {_num(rng.uniform(-180, 180))}"'
    if form == 3:
        x = rng.normal(size=3)
        y = np.cross(x, rng.normal(size=3))
        return f'xyaxes="{_vec(x)} {_vec(y)}"'
    if form == 4:
        return f'zaxis="{_vec(rng.normal(size=3))}"'
    return f'euler="0 0 {int(rng.choice([0, 90, -90, 180]))}"'  # special angles


def _moments(rng: np.random.Generator) -> np.ndarray:
    """Principal moments of some mass distribution (b + c, a + c, a + b): a physical body's."""
    a, b, c = rng.uniform(0.005, 0.1, 3)
    return np.array([b + c, a + c, a + b])


def _inertial(rng: np.random.Generator, body: int) -> str:
    mass = rng.uniform(0.3, 5.0)
    pos = rng.uniform(-0.1, 0.1, 3)
    kind = rng.integers(3)
    if kind == 0:
        return (
            f'<inertial pos="{_vec(pos)}" mass="{_num(mass)}" diaginertia="{_vec(_moments(rng))}"/>'
        )
    if kind == 1:
        rotation, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        # written to DIGITS digits, the tensor must stay physical: margin in the moments
        tensor = rotation @ np.diag(_moments(rng) + 0.01) @ rotation.T
        full = (tensor[0, 0], tensor[1, 1], tensor[2, 2], tensor[0, 1], tensor[0, 2], tensor[1, 2])
        return f'<inertial pos="{_vec(pos)}" mass="{_num(mass)}" fullinertia="{_vec(full)}"/>'
    return (
        f'<inertial pos="{_vec(pos)}" {_orientation(rng)} mass="{_num(mass)}" '
        f'diaginertia="{_vec(_moments(rng))}"/>'
    )


def random_mjcf(seed: int, n: int, meshes: bool = True) -> str:
    """An `n`-joint serial arm; with `meshes`, geoms drawn from mesh files that are not there."""
    rng = np.random.default_rng(seed)
    welded = int(rng.integers(1, n)) if n > 1 else None  # a jointless body inside the chain
    lines = [f'<mujoco model="random_mjcf_{n}_{seed}">', '  <compiler angle="degree"/>']
    if meshes:
        lines += ['  <asset>', '    <mesh name="shell" file="assets/shell.stl"/>',
                  '    <material name="grey" rgba="0.5 0.5 0.5 1"/>', '  </asset>']  # fmt: skip
    lines.append("  <worldbody>")
    depth = 2
    for i in range(n):
        pad = " " * depth
        lines.append(f'{pad}<body name="link{i + 1}" pos="{_vec(rng.uniform(-0.3, 0.3, 3))}" '
                     f"{_orientation(rng)}>")  # fmt: skip
        kind = "slide" if rng.uniform() < 0.25 else "hinge"
        axis = rng.normal(size=3) if rng.uniform() < 0.7 else np.eye(3)[rng.integers(3)]
        lines.append(
            f'{pad}  <joint name="joint{i + 1}" type="{kind}" axis="{_vec(axis)}" '
            f'pos="{_vec(rng.uniform(-0.05, 0.05, 3))}" armature="{_num(rng.uniform(0, 0.1))}" '
            f'damping="{_num(rng.uniform(0, 0.5))}"/>'
        )
        if i % 3 == 2:  # inertia from primitive geoms (MuJoCo computes it)
            end, density = _vec(rng.uniform(-0.2, 0.2, 3)), _num(rng.uniform(500, 3000))
            lines.append(
                f'{pad}  <geom type="capsule" size="0.04" fromto="0 0 0 {end}" '
                f'density="{density}"/>'
            )
        else:
            lines.append(f"{pad}  {_inertial(rng, i)}")
            if meshes:
                lines.append(f'{pad}  <geom type="mesh" mesh="shell" material="grey"/>')
        depth += 2
        if welded == i + 1:
            pad = " " * depth
            lines.append(f'{pad}<body name="welded{i + 1}" pos="{_vec(rng.uniform(-0.1, 0.1, 3))}" '
                         f"{_orientation(rng)}>")  # fmt: skip
            lines.append(f"{pad}  {_inertial(rng, i)}")
            depth += 2
    pad = " " * depth
    lines.append(f'{pad}<body name="tool" pos="0 0 0.1">')
    lines.append(f'{pad}  <inertial pos="0 0 0.02" mass="0.4" diaginertia="0.001 0.001 0.0005"/>')
    lines.append(f'{pad}  <site name="tcp"/>')
    lines.append(f"{pad}</body>")
    while depth > 2:
        depth -= 2
        lines.append(" " * depth + "</body>")
    lines += ["  </worldbody>", "</mujoco>", ""]
    return "\n".join(lines)
