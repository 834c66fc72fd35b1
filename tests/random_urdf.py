"""Seeded random serial URDFs, as text, for the URDF-input tests (and benchmarks).

`random_urdf(seed, n)`: a chain from `base_link` to a single leaf with n moving joints —
revolute, continuous and prismatic mixed (never all prismatic) — with nothing special about it:
  - joint origins with arbitrary xyz and rpy (angles printed with 15 significant digits);
  - joint axes in no particular direction: random unit vectors printed with 8 decimals (so never
    exactly normalised), some of them scaled by a factor in [0.5, 2];
  - fixed joints before the first moving joint, in the middle of the chain (one or two in a row,
    the links they add carrying their own <inertial> or none) and at the end (a payload with
    mass, then a massless `tool0`): a reader must merge them into the moving bodies;
  - every <inertial> with its own origin (xyz and rpy) and a full tensor (products of inertia)
    about the COM in that rotated frame; physically consistent: the principal moments come from
    positive second moments (I1 = s2 + s3, ...), so they are positive and satisfy the triangle
    inequality with a margin far above the printing precision;
  - <limit effort velocity lower upper> on every moving joint (continuous: effort and velocity
    only), <dynamics damping="0" friction="0"> on some, <visual>/<collision> boxes on some links,
    a <material> and a <transmission>: things a dynamics reader must ignore;
  - the <link> and <joint> elements in a shuffled document order (a reader must follow
    parent/child, not the order of the file), comments, an XML declaration.
With `omit_defaults=True` some optional elements are left out instead of written with their
default value: a joint <origin> (identity), its `rpy` (0 0 0), an <axis> (1 0 0), an inertial
<origin> (identity). (The six <inertia> attributes are all required: urdfdom refuses a file
without one, and so should a reader.)

The robot is named `Random-URDF <n> <seed>` (`random_urdf_name` gives the C identifier a reader
makes of it). The same arguments always give the same text (numpy `default_rng(seed)`, nothing
else random).

`random_urdf_spec_yaml(...)`: a YAML spec around a URDF file (`urdf: {file, base, tip}`) with a
gravity vector, linear and nonlinear PD+ gains, a trajectory and a short simulation.
`chain_joints(text, base, tip)` and `sub_chain_urdf(text, base, tip)`: the joints on the path
between two links, and the URDF of that sub-chain alone (the tests' way to give Pinocchio the
same chain a spec's `base`/`tip` select). These read trusted text only (the tests' own URDFs).

python tests/random_urdf.py SEED N [--no-fixed] [--omit-defaults]   # print one URDF
"""

from __future__ import annotations

import re
import sys
import xml.etree.ElementTree as ET

import numpy as np

DIGITS = 10  # significant digits of lengths, masses and inertias
ANGLE_DIGITS = 15  # significant digits of the rpy angles
AXIS_DECIMALS = 8
MOVING = ("revolute", "continuous", "prismatic")


def _num(x: float, digits: int = DIGITS) -> str:
    """`x` with `digits` significant digits (exponent form where that is shorter, as C prints)."""
    text = f"{float(x):.{digits}g}"
    return "0" if text in ("-0", "0") else text


def _triple(values, digits: int = DIGITS) -> str:
    return " ".join(_num(v, digits) for v in values)


def _rotation(rng: np.random.Generator) -> np.ndarray:
    """A random rotation matrix (QR of a Gaussian matrix, signs fixed, det +1)."""
    q, r = np.linalg.qr(rng.standard_normal((3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def _rpy(rng: np.random.Generator) -> np.ndarray:
    return np.array(
        [rng.uniform(-np.pi, np.pi), rng.uniform(-np.pi / 2, np.pi / 2), rng.uniform(-np.pi, np.pi)]
    )


def c_identifier(name: str) -> str:
    """A robot name made a lower-case C identifier, for names of letters, digits, spaces and
    single separators (`My-Robot 2` -> `my_robot_2`), the only ones the tests derive."""
    return re.sub(r"[^a-z0-9]+", "_", name.strip().lower()).strip("_")


def random_urdf_name(seed: int, n: int) -> str:
    """The C identifier of `random_urdf(seed, n)`'s robot."""
    return c_identifier(f"Random-URDF {n} {seed}")


class _Writer:
    """The elements of one URDF, drawn from one generator in a fixed order."""

    def __init__(self, rng: np.random.Generator, omit_defaults: bool):
        self.rng = rng
        self.omit = omit_defaults
        self.links: list[str] = []
        self.joints: list[str] = []

    def _skip(self, probability: float = 0.3) -> bool:
        """Leave an optional element out? (Draws a number either way: the same stream.)"""
        draw = self.rng.random()
        return self.omit and draw < probability

    def origin(self, scale: float, indent: str) -> str:
        xyz = self.rng.uniform(-scale, scale, 3)
        rpy = _rpy(self.rng)
        if self._skip(0.25):
            return ""
        if self._skip(0.35):
            return f'{indent}<origin xyz="{_triple(xyz)}"/>\n'
        return f'{indent}<origin xyz="{_triple(xyz)}" rpy="{_triple(rpy, ANGLE_DIGITS)}"/>\n'

    def inertial(self) -> str:
        """A body of 0.3 to 5 kg, some 5 to 30 cm across, its COM within 0.12 m of the origin."""
        rng = self.rng
        mass = rng.uniform(0.3, 5.0)
        s = mass * rng.uniform(5e-4, 2e-2, 3)
        principal = np.array([s[1] + s[2], s[0] + s[2], s[0] + s[1]])
        rotation = _rotation(rng)
        tensor = rotation @ np.diag(principal) @ rotation.T
        tensor = (tensor + tensor.T) / 2
        origin = self.origin(0.12, "      ")
        entries = {"ixx": (0, 0), "ixy": (0, 1), "ixz": (0, 2), "iyy": (1, 1), "iyz": (1, 2),
                   "izz": (2, 2)}  # fmt: skip
        attributes = " ".join(f'{key}="{_num(tensor[r, c])}"' for key, (r, c) in entries.items())
        return (
            "    <inertial>\n"
            f"{origin}"
            f'      <mass value="{_num(mass)}"/>\n'
            f"      <inertia {attributes}/>\n"
            "    </inertial>\n"
        )

    def link(self, name: str, inertial: bool) -> None:
        body = self.inertial() if inertial else ""
        if self.rng.random() < 0.4:  # geometry: ignored by the dynamics
            size = _triple(self.rng.uniform(0.02, 0.2, 3))
            body += (
                f'    <visual>\n      <origin xyz="{_triple(self.rng.uniform(-0.1, 0.1, 3))}"/>\n'
                f'      <geometry><box size="{size}"/></geometry>\n'
                '      <material name="grey"/>\n    </visual>\n'
                f'    <collision><geometry><cylinder radius="0.04" length="{_num(0.1)}"/>'
                "</geometry></collision>\n"
            )
        self.links.append(f'  <link name="{name}">\n{body}  </link>\n' if body else
                          f'  <link name="{name}"/>\n')  # fmt: skip

    def fixed(self, name: str, parent: str, child: str) -> None:
        origin = self.origin(0.25, "    ")
        self.joints.append(
            f'  <joint name="{name}" type="fixed">\n'
            f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n{origin}  </joint>\n'
        )

    def moving(self, name: str, kind: str, parent: str, child: str) -> float:
        rng = self.rng
        origin = self.origin(0.3, "    ")
        axis = rng.standard_normal(3)
        axis /= np.linalg.norm(axis)
        if rng.random() < 0.3:
            axis *= rng.uniform(0.5, 2.0)  # URDF asks for a unit vector; readers normalise it
        axis_text = " ".join(f"{a:.{AXIS_DECIMALS}f}" for a in axis)
        if self._skip(0.3):
            axis_line = ""  # the default axis, 1 0 0
        else:
            axis_line = f'    <axis xyz="{axis_text}"/>\n'
        effort = float(_num(rng.uniform(5.0, 300.0), 6))
        velocity = rng.uniform(1.0, 5.0)
        span = (rng.uniform(0.1, 0.5), rng.uniform(0.1, 0.5)) if kind == "prismatic" else (
            rng.uniform(1.0, 3.0), rng.uniform(1.0, 3.0))  # fmt: skip
        if kind == "continuous":
            limit = f'    <limit effort="{_num(effort)}" velocity="{_num(velocity, 6)}"/>\n'
        else:
            limit = (
                f'    <limit lower="{_num(-span[0], 6)}" upper="{_num(span[1], 6)}" '
                f'effort="{_num(effort)}" velocity="{_num(velocity, 6)}"/>\n'
            )
        dynamics = '    <dynamics damping="0" friction="0"/>\n' if rng.random() < 0.5 else ""
        self.joints.append(
            f'  <joint name="{name}" type="{kind}">\n'
            f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
            f"{origin}{axis_line}{limit}{dynamics}  </joint>\n"
        )
        return effort


def random_urdf(
    seed: int, n: int, *, fixed_joints: bool = True, omit_defaults: bool = False
) -> str:
    """A random serial URDF with n moving joints `joint1` ... `joint<n>` (see the module doc).

    Each moving joint is revolute (p = 0.45), continuous (0.3) or prismatic (0.25), never all
    prismatic; joint i moves `link<i>`, which always has an <inertial>. With `fixed_joints`:
    a fixed `mount` link after `base_link` (p = 0.6), after each `link<i>` but the last a fixed
    `flange<i>` (p = 0.5, at least one in the chain when n >= 2; 3 in 4 with an <inertial>, the
    one that is guaranteed always), sometimes a second one `flange<i>b`, and at the end a
    `payload` with mass (p = 0.6) and a massless `tool0`, the leaf.
    """
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    rng = np.random.default_rng(seed)
    kinds = rng.choice(np.array(MOVING), n, p=[0.45, 0.3, 0.25])
    if (kinds == "prismatic").all():
        kinds[rng.integers(n)] = "revolute"
    forced = int(rng.integers(1, n)) if fixed_joints and n >= 2 else 0
    w = _Writer(rng, omit_defaults)
    w.link("base_link", inertial=rng.random() < 0.5)  # fixed to the world: its mass never acts
    previous = "base_link"
    if fixed_joints and rng.random() < 0.6:
        w.link("mount", inertial=rng.random() < 0.5)
        w.fixed("base_to_mount", previous, "mount")
        previous = "mount"
    for i in range(1, n + 1):
        w.link(f"link{i}", inertial=True)
        w.moving(f"joint{i}", str(kinds[i - 1]), previous, f"link{i}")
        previous = f"link{i}"
        if not fixed_joints or i == n:
            continue
        if i == forced or rng.random() < 0.5:
            w.link(f"flange{i}", inertial=i == forced or rng.random() < 0.75)
            w.fixed(f"link{i}_to_flange{i}", previous, f"flange{i}")
            previous = f"flange{i}"
            if rng.random() < 0.25:
                w.link(f"flange{i}b", inertial=rng.random() < 0.5)
                w.fixed(f"flange{i}_to_flange{i}b", previous, f"flange{i}b")
                previous = f"flange{i}b"
    if fixed_joints:
        if rng.random() < 0.6:
            w.link("payload", inertial=True)
            w.fixed("payload_joint", previous, "payload")
            previous = "payload"
        w.link("tool0", inertial=False)
        w.fixed("tool0_joint", previous, "tool0")
    elements = w.links + w.joints
    order = rng.permutation(len(elements))
    transmission = (
        '  <transmission name="joint1_transmission">\n'
        "    <type>transmission_interface/SimpleTransmission</type>\n"
        '    <joint name="joint1"><hardwareInterface>hardware_interface/EffortJointInterface'
        "</hardwareInterface></joint>\n"
        '    <actuator name="joint1_motor"><mechanicalReduction>1</mechanicalReduction>'
        "</actuator>\n  </transmission>\n"
    )
    return (
        '<?xml version="1.0" encoding="utf-8"?>\n'
        f"<!-- tests/random_urdf.py: random_urdf(seed={seed}, n={n}, fixed_joints={fixed_joints},"
        f" omit_defaults={omit_defaults}) -->\n"
        f'<robot name="Random-URDF {n} {seed}">\n'
        '  <material name="grey"><color rgba="0.5 0.5 0.5 1"/></material>\n'
        + "".join(elements[k] for k in order)
        + transmission
        + "</robot>\n"
    )


def long_chain_urdf(fixed: int, moving: int = 1, seed: int = 0) -> str:
    """`moving` revolute joints from `base_link`, then `fixed` links in a row, each fixed to the
    one before with a random origin and carrying a random <inertial>: the hostile long chains
    of a limits test (`fixed` in the thousands) or a long body to merge (a few hundred)."""
    rng = np.random.default_rng(seed)

    def inertial() -> str:
        xyz, rpy = _triple(rng.uniform(-0.1, 0.1, 3)), _triple(rng.uniform(-1, 1, 3))
        s2 = rng.uniform(0.001, 0.01, 3)
        moments = (s2[1] + s2[2], s2[0] + s2[2], s2[0] + s2[1])
        mass = _num(rng.uniform(0.1, 2))
        return (
            f'<inertial><origin xyz="{xyz}" rpy="{rpy}"/><mass value="{mass}"/>'
            f'<inertia ixx="{_num(moments[0])}" ixy="0" ixz="0" iyy="{_num(moments[1])}" iyz="0" '
            f'izz="{_num(moments[2])}"/></inertial>'
        )

    out = ['<?xml version="1.0"?>', f'<robot name="long chain {fixed} {moving}">',
           '  <link name="base_link"/>']  # fmt: skip
    previous = "base_link"
    for i in range(moving):
        out.append(f'  <link name="m{i}">{inertial()}</link>')
        out.append(
            f'  <joint name="j{i}" type="revolute"><parent link="{previous}"/><child link="m{i}"/>'
            f'<origin xyz="0 0 0.1" rpy="{_triple(rng.uniform(-1, 1, 3))}"/><axis xyz="0 0 1"/>'
            '<limit effort="10" velocity="1" lower="-3" upper="3"/></joint>'
        )
        previous = f"m{i}"
    for i in range(fixed):
        out.append(f'  <link name="f{i}">{inertial()}</link>')
        out.append(
            f'  <joint name="fixed{i}" type="fixed"><parent link="{previous}"/>'
            f'<child link="f{i}"/><origin xyz="{_triple(rng.uniform(-0.05, 0.05, 3))}" '
            f'rpy="{_triple(rng.uniform(-1, 1, 3))}"/></joint>'
        )
        previous = f"f{i}"
    return "\n".join([*out, "</robot>", ""])


def random_urdf_spec_yaml(
    urdf_file: str,
    base: str,
    tip: str,
    *,
    name: str,
    ndof: int,
    seed: int = 0,
    gravity: bool = True,
) -> str:
    """A YAML spec `name` that takes its chain from `urdf_file` (relative to the spec's folder)
    between `base` and `tip` (ndof moving joints), with seeded gains, a trajectory and a short
    simulation; `gravity`: a random 9.81 m/s^2 vector in no particular direction (else none is
    written and the URDF default [0, 0, -9.81] applies)."""
    rng = np.random.default_rng(seed)
    direction = rng.standard_normal(3)
    direction *= 9.81 / np.linalg.norm(direction)

    def vector(values) -> str:
        return "[" + ", ".join(_num(v, 8) for v in values) + "]"

    lines = [
        f"# tests/random_urdf.py random_urdf_spec_yaml({urdf_file!r}, {base!r}, {tip!r})",
        f"name: {name}",
        f"description: the chain {base} -> {tip} of {urdf_file}",
        f"urdf: {{file: {urdf_file}, base: {base}, tip: {tip}}}",
    ]
    if gravity:
        lines.append(f"gravity: {vector(direction)}")
    lines += [
        "controller:",
        "  linear:",
        f"    kp: {vector(rng.uniform(5, 50, ndof))}",
        f"    kv: {vector(rng.uniform(2, 20, ndof))}",
        "  nonlinear:",
        f"    kp: {vector(rng.uniform(5, 50, ndof))}",
        f"    kv: {vector(rng.uniform(2, 20, ndof))}",
        f"    alpha: {vector(rng.uniform(0.5, 2, ndof))}",
        f"    beta: {vector(rng.uniform(0.5, 2, ndof))}",
        "trajectory:",
        "  q_d: ["
        + ", ".join(f'"{_num(rng.uniform(0.1, 0.4), 4)}*sin(t)"' for _ in range(ndof))
        + "]",
        "simulation:",
        "  t_final: 0.1",
    ]
    return "\n".join(lines) + "\n"


# --- reading the tests' own (trusted) URDF text back -------------------------------------------


def _tree(text: str):
    root = ET.fromstring(text)
    links = {link.get("name"): link for link in root.findall("link")}
    joints = root.findall("joint")
    parent_joint = {j.find("child").get("link"): j for j in joints}
    children: dict[str, list] = {name: [] for name in links}
    for j in joints:
        children[j.find("parent").get("link")].append(j)
    return root, links, parent_joint, children


def _leaf(base: str, children: dict) -> str:
    link = base
    while children[link]:
        (joint,) = children[link]  # serial below base
        link = joint.find("child").get("link")
    return link


def _path(text: str, base: str | None, tip: str | None):
    root, links, parent_joint, children = _tree(text)
    if base is None:
        (base,) = [name for name in links if name not in parent_joint]
    tip = tip or _leaf(base, children)
    path, link = [], tip
    while link != base:
        joint = parent_joint[link]
        path.append(joint)
        link = joint.find("parent").get("link")
    return root, list(reversed(path)), base, tip, children


def chain_joints(text: str, base: str | None = None, tip: str | None = None) -> list[dict]:
    """The moving joints from `base` (default the root) to `tip` (default the single leaf), in
    chain order: {name, type, effort}."""
    _, path, _, _, _ = _path(text, base, tip)
    out = []
    for joint in path:
        if joint.get("type") in MOVING:
            limit = joint.find("limit")
            effort = limit.get("effort") if limit is not None else None
            out.append({"name": joint.get("name"), "type": joint.get("type"),
                        "effort": None if effort is None else float(effort)})  # fmt: skip
    return out


def sub_chain_urdf(text: str, base: str, tip: str) -> str:
    """The URDF of the chain base -> tip alone, `base` its root: the links on the path, the
    links fixed to them off the path (side branches, merged into the bodies), and everything
    past the chain's last moving joint with its moving joints made fixed (locked at 0, as
    pdcodegen locks them by default; every joint here has 0 within its limits)."""
    root, path, base, tip, children = _path(text, base, tip)
    keep_links = {base} | {j.find("child").get("link") for j in path}
    keep_joints = {id(j) for j in path}
    last = max((i for i, j in enumerate(path) if j.get("type") in MOVING), default=len(path))
    past = {j.find("child").get("link") for j in path[last:]}  # the last body's path links
    stack = list(keep_links)
    while stack:  # fixed side branches of kept links; past the last joint, everything
        link = stack.pop()
        for joint in children[link]:
            child = joint.find("child").get("link")
            if child in keep_links:
                continue
            if joint.get("type") != "fixed" and link not in past:
                continue
            if joint.get("type") != "fixed":
                limit = joint.find("limit")
                low = float(limit.get("lower", "0")) if limit is not None else 0.0
                high = float(limit.get("upper", "0")) if limit is not None else 0.0
                assert joint.get("type") == "continuous" or low <= 0 <= high
                joint.set("type", "fixed")
            if link in past:
                past.add(child)
            keep_links.add(child)
            keep_joints.add(id(joint))
            stack.append(child)
    for element in list(root):
        if element.tag == "link" and element.get("name") not in keep_links:
            root.remove(element)
        elif element.tag == "joint" and id(element) not in keep_joints:
            root.remove(element)
        elif element.tag == "transmission":
            root.remove(element)
    return ET.tostring(root, encoding="unicode") + "\n"


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    flags = {a for a in argv if a.startswith("--")}
    numbers = [a for a in argv if not a.startswith("--")]
    if len(numbers) != 2 or not flags <= {"--no-fixed", "--omit-defaults"}:
        print(__doc__.strip().splitlines()[-1].strip(), file=sys.stderr)
        return 2
    sys.stdout.write(
        random_urdf(
            int(numbers[0]),
            int(numbers[1]),
            fixed_joints="--no-fixed" not in flags,
            omit_defaults="--omit-defaults" in flags,
        )
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
