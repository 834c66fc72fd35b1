"""URDF input: a serial chain between a base and a tip link, read into exact numbers.

Parsed with `urdf_parser_py`, ROS's own Python parser of the format (the ros/urdf_parser_py
project, on PyPI): small (lxml and PyYAML), and it keeps each `<origin>` as the xyz and rpy it
was written with, which the exact derivation needs (a rotation built from sin/cos of the rpy
angles is orthogonal exactly; a matrix of rounded entries would not be). A URDF is untrusted
input: before the parser sees it the text must be UTF-8 of bounded size with no DOCTYPE, so no
entity can be expanded and no external resource referred to, and it is parsed once by a
hardened lxml parser (no network, no DTD, no entity resolution) that every later step trusts.

The chain: from `base` to `tip` (by default the root link and the single leaf), through
revolute, continuous and prismatic joints (`continuous` is revolute without limits) and fixed
joints. Each moving joint's body is its child link together with every link rigidly attached to
it by fixed joints (side branches too, such as a camera mount): their masses, centres of mass
and inertias are combined in the chain stage, exactly. Mimic, floating and planar joints, a
moving joint off the chain, and a moving link with no mass at all are errors naming the element.
"""

from __future__ import annotations

import re
from contextvars import ContextVar
from dataclasses import dataclass
from decimal import Decimal

import sympy as sp

from ..errors import SpecError
from ..safe_text import visible
from . import limits

MAX_URDF_BYTES = 5_000_000  # vendors' URDFs with comments are a few hundred kB
# An rpy angle within this of a multiple of pi/6 is taken as that multiple: `1.570796327` is
# pi/2 written to ten digits, and exact sin/cos keep the structural zeros of the model (the
# rounded angle would make cos = 2e-10 a term of every product). The bound keeps the model within
# 1e-9 of the file's numbers (M, C, G move by ~2.5x the angle change); farther angles
# (`1.5708`, `1.5707963`) are kept exactly as written.
SNAP_TOLERANCE = sp.Rational(3, 10**10)
MOVING = {"revolute": "revolute", "continuous": "revolute", "prismatic": "prismatic"}
_SNAP: ContextVar[bool] = ContextVar("snap", default=True)  # of the read in progress
_FLUSHED: ContextVar[list[str]] = ContextVar("flushed")  # numbers taken as 0, where
_NUMBER = re.compile(r"[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?", re.ASCII)


@dataclass(frozen=True)
class Origin:
    """A URDF <origin>: translation xyz, then rotation Rz(yaw) Ry(pitch) Rx(roll); exact."""

    xyz: tuple[sp.Expr, sp.Expr, sp.Expr]
    rpy: tuple[sp.Expr, sp.Expr, sp.Expr]


@dataclass(frozen=True)
class Inertial:
    """A link's <inertial>: mass, the COM frame in the link frame, the tensor about the COM in
    that frame."""

    mass: sp.Expr
    origin: Origin
    inertia: sp.Matrix


@dataclass(frozen=True)
class Part:
    """A link of a moving joint's body, with the fixed origins from the joint's child frame."""

    link: str
    path: tuple[Origin, ...]  # composed in order: child frame -> ... -> this link's frame
    inertial: Inertial | None


@dataclass(frozen=True)
class Segment:
    """One moving joint: the fixed origins from the previous moving frame (fixed joints, then
    its own <origin>), its axis and kind, and the body it moves."""

    joint: str
    kind: str  # revolute | prismatic
    placement: tuple[Origin, ...]
    axis: tuple[sp.Expr, sp.Expr, sp.Expr]  # as written; normalised by the chain stage
    effort: sp.Expr | None
    damping: sp.Expr | None  # <dynamics damping>: viscous friction, N m s/rad (N s/m)
    friction: sp.Expr | None  # <dynamics friction>: Coulomb friction, N m (N)
    parts: tuple[Part, ...]


@dataclass(frozen=True)
class UrdfChain:
    """The chain a spec's `urdf:` section (or a URDF alone) describes."""

    file: str
    robot: str  # the URDF's robot name, as written
    base: str
    tip: str
    segments: tuple[Segment, ...]
    notes: tuple[str, ...] = ()  # angles taken as exact multiples of pi/6


def snapped_angle(value: sp.Expr) -> sp.Expr:
    """`value`, or the multiple of pi/6 within `SNAP_TOLERANCE` of it."""
    multiple = sp.Integer(round(float(value) / (float(sp.pi) / 6)))
    exact = multiple * sp.pi / 6
    if exact != value and abs(sp.N(value - exact, 30)) <= SNAP_TOLERANCE:
        return exact
    return value


def c_identifier(text: str) -> str:
    """A URDF name made a lower-case C identifier: `My-Robot 2` -> `my_robot_2`."""
    out = re.sub(r"[^a-z0-9_]+", "_", text.strip().lower()).strip("_")
    if out and not out[0].isalpha():
        out = "r_" + out
    return out[:64]


def _fail(path: str, where: str, problem: str) -> SpecError:
    return SpecError(path, where, problem)


def _checked_text(path: str, data: bytes) -> str:
    if len(data) > MAX_URDF_BYTES:
        raise _fail(path, "", f"a URDF is at most {MAX_URDF_BYTES} bytes")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        message = f"expected UTF-8 text, found an invalid byte at {exc.start}"
        raise _fail(path, "", message) from None
    if re.search(r"<!\s*(DOCTYPE|ENTITY)", text, re.IGNORECASE):
        raise _fail(
            path,
            "DOCTYPE",
            "a URDF may not declare a DOCTYPE or entities (untrusted XML: no entity is expanded "
            "and no external reference followed)",
        )
    return text


def _xml_root(path: str, text: str):
    from lxml import etree

    parser = etree.XMLParser(
        resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False,
        remove_comments=True, remove_pis=True,
    )  # fmt: skip
    try:
        root = etree.fromstring(text.encode("utf-8"), parser=parser)
    except etree.XMLSyntaxError as exc:
        line = getattr(exc, "lineno", None)
        where = f"line {line}" if line else ""
        message = str(exc)
        if "XML_PARSE_HUGE" in message:  # libxml2's limits for untrusted documents
            message = (
                "elements nested more than 256 deep, or one text or name beyond 10 MB: the "
                "limit of the XML parser for untrusted input"
            )
        raise _fail(path, where, f"malformed XML: {visible(message)[:200]}") from None
    if root.tag != "robot":
        raise _fail(path, f"<{visible(str(root.tag))[:40]}>", "expected a <robot> element")
    return root


def _number(path: str, where: str, text) -> sp.Expr:
    """An exact number; below `limits.URDF_ZERO_BELOW` in magnitude it is 0 (CAD exporters
    write 2.7629E-18 for zero), recorded for the chain's note."""
    text = str(text).strip()
    if not _NUMBER.fullmatch(text) or len(text) > limits.MAX_NUMBER_CHARS:
        got = _quoted(text) if text.isascii() else f"{_escaped(text)} (write ASCII digits 0-9)"
        raise _fail(path, where, f"expected a decimal number, got {got}")
    magnitude = Decimal(text.lstrip("+-"))  # exact and cheap at any exponent
    if magnitude and magnitude < limits.URDF_ZERO_BELOW:
        flushed = _FLUSHED.get(None)
        if flushed is not None:
            flushed.append(f"{where} {visible(text)}")
        return sp.Integer(0)
    problem = limits.literal_problem(text.lstrip("+-"))
    if problem:
        raise _fail(path, where, f"{problem}, got {_quoted(text)}")
    return sp.Rational(text)


def _triple(path: str, where: str, text: str | None, default: str) -> tuple:
    parts = (text if text is not None else default).split()
    if len(parts) != 3:
        raise _fail(path, where, f"expected 3 numbers, got {_quoted(str(text))}")
    return tuple(_number(path, where, p) for p in parts)


def _origin(path: str, where: str, element, notes: list | None = None) -> Origin:
    if element is None:
        return Origin((0, 0, 0), (0, 0, 0))
    rpy = _triple(path, f"{where} <origin rpy>", element.get("rpy"), "0 0 0")
    exact = tuple(snapped_angle(a) for a in rpy) if _SNAP.get() else rpy
    if notes is not None:
        for axis, written, taken in zip("rpy", rpy, exact, strict=True):
            # below 1e-15 the file wrote the multiple itself, to double precision: no note
            if taken != written and abs(sp.N(written - taken, 20)) > sp.Float("1e-15"):
                notes.append(
                    f"{where} <origin rpy> {axis} = {sp.N(written, 12)} taken as {taken} "
                    f"(differs by {float(abs(sp.N(written - taken, 20))):.1e} rad)"
                )
    return Origin(_triple(path, f"{where} <origin xyz>", element.get("xyz"), "0 0 0"), exact)


def _name(element) -> str:
    return visible(element.get("name", "?"))[:80]


def _inertial(path: str, link, notes: list) -> Inertial | None:
    inertial = link.find("inertial")
    if inertial is None:
        return None
    where = f"link '{_name(link)}' <inertial>"
    mass_el = inertial.find("mass")
    tensor = inertial.find("inertia")
    if mass_el is None or tensor is None:
        raise _fail(path, where, "expected <mass value> and <inertia ixx ... izz>")
    mass = _number(path, f"{where} <mass>", mass_el.get("value", ""))
    if mass < 0:
        raise _fail(path, f"{where} <mass>", f"expected a mass >= 0, got {mass}")
    get = {
        key: _number(path, f"{where} <inertia {key}>", tensor.get(key, "0"))
        for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    }
    matrix = sp.Matrix(
        [
            [get["ixx"], get["ixy"], get["ixz"]],
            [get["ixy"], get["iyy"], get["iyz"]],
            [get["ixz"], get["iyz"], get["izz"]],
        ]
    )
    for rows in ((0,), (1,), (2,), (0, 1), (0, 2), (1, 2), (0, 1, 2)):
        if matrix.extract(list(rows), list(rows)).det() < 0:
            raise _fail(path, f"{where} <inertia>", "inertia tensor must be positive semi-definite")
    return Inertial(mass, _origin(path, where, inertial.find("origin"), notes), matrix)


def read_urdf(
    path: str, data: bytes, base: str | None = None, tip: str | None = None, snap: bool = True
) -> UrdfChain:
    """The serial chain of the URDF `data` (the file's bytes) between `base` and `tip`;
    `snap`: rpy angles within `SNAP_TOLERANCE` of a multiple of pi/6 are taken as it.

    Every check that bounds the work comes first, each linear in the file: its size, then the
    element counts (`limits.MAX_URDF_*`), then the link graph (one tree), then every number
    attribute's syntax, and only then the format's own parser and the chain."""
    text = _checked_text(path, data)
    root = _xml_root(path, text)
    links, joints = _elements(path, root)
    children, parent_joint = _tree(path, links, joints)
    _check_number_syntax(path, root)
    _parse_with_urdf_parser_py(path, text)
    roots = [name for name in links if name not in parent_joint]
    base = base or roots[0]
    if base not in links:
        raise _fail(path, "base", f"no link named {visible(base)[:60]!r}")
    if tip is None:
        tip = _default_tip(path, base, children, parent_joint)
    if tip not in links:
        raise _fail(path, "tip", f"no link named {visible(tip)[:60]!r}")
    chain = _path(path, base, tip, parent_joint)
    moving = sum(joint.get("type") in MOVING for joint in chain)
    if moving > limits.MAX_LINKS:  # before any number of the chain is read
        raise _fail(
            path, "<robot>",
            f"{moving} moving joints between '{visible(base)[:40]}' and '{visible(tip)[:40]}'; "
            f"at most {limits.MAX_LINKS} are supported (see Limits in docs/spec-format.md)",
        )  # fmt: skip
    for joint in chain:  # only the chain's joints are driven; a gripper's beyond it may mimic
        if joint.find("mimic") is not None:
            where = f"joint '{_name(joint)}'"
            raise _fail(path, where, "mimic joints are not supported (every joint is driven)")
    notes: list[str] = []
    flushed: list[str] = []
    _SNAP.set(snap)
    _FLUSHED.set(flushed)
    segments = _segments(path, chain, links, children, notes)
    if not segments:
        between = f"'{visible(base)}' and '{visible(tip)}'"
        raise _fail(path, "<robot>", f"no moving joint between {between}")
    if flushed:
        notes.append(_flush_note(flushed))
    return UrdfChain(path, root.get("name", ""), base, tip, tuple(segments), tuple(notes))


def _flush_note(flushed: list[str]) -> str:
    shown = "; ".join(flushed[:3]) + ("; ..." if len(flushed) > 3 else "")
    return (
        f"{len(flushed)} number{'s' if len(flushed) > 1 else ''} of magnitude below "
        f"{limits.URDF_ZERO_BELOW:.0e} taken as 0 (CAD round-off of zero): {shown}"
    )


def _elements(path: str, root) -> tuple[dict, dict]:
    """The <link> and <joint> elements by name, counted against the limits first."""
    counted = (
        ("elements", sum(1 for _ in root.iter()), limits.MAX_URDF_ELEMENTS),
        ("<link> elements", len(root.findall("link")), limits.MAX_URDF_LINKS),
        ("<joint> elements", len(root.findall("joint")), limits.MAX_URDF_LINKS),
    )
    for what, count, most in counted:
        if count > most:
            raise _fail(
                path, "<robot>",
                f"{count} {what}; a URDF may have at most {most} (see Limits in "
                "docs/spec-format.md)",
            )  # fmt: skip
    links: dict = {}
    for link in root.findall("link"):
        name = link.get("name")
        if not name:
            raise _fail(path, _line(link, "<link>"), "a link without a name")
        if name in links:
            raise _fail(path, _line(link, f"link '{_name(link)}'"), "appears twice")
        links[name] = link
    joints: dict = {}
    for joint in root.findall("joint"):
        name = joint.get("name")
        if not name:
            raise _fail(path, _line(joint, "<joint>"), "a joint without a name")
        if name in joints:
            raise _fail(path, _line(joint, f"joint '{_name(joint)}'"), "appears twice")
        joints[name] = joint
    return links, joints


def _line(element, where: str) -> str:
    line = getattr(element, "sourceline", None)
    return f"line {line}, {where}" if line else where


def _tree(path: str, links: dict, joints: dict) -> tuple[dict, dict]:
    """children (link -> its child joints) and parent_joint (link -> its parent joint), once
    the links and joints are checked to form one tree: every joint names two existing links,
    no link has two parents, one root, no cycle. Iterative: a 10,000-link chain is fine."""
    children: dict[str, list] = {name: [] for name in links}
    parent_joint: dict[str, object] = {}
    for joint in joints.values():
        where = _line(joint, f"joint '{_name(joint)}'")
        kind = joint.get("type", "")
        if kind in ("floating", "planar"):
            raise _fail(path, where, f"{kind} joints are not supported (a serial arm only)")
        if kind not in (*MOVING, "fixed"):
            raise _fail(
                path, where,
                f"unknown joint type {visible(kind)[:20]!r} (expected revolute, continuous, "
                "prismatic or fixed)",
            )  # fmt: skip
        ends = {}
        for role in ("parent", "child"):
            element = joint.find(role)
            link = element.get("link") if element is not None else None
            if link is None:
                raise _fail(path, where, f"expected a <{role} link=\"...\"> element")
            if link not in links:
                shown = visible(str(link))[:60]
                raise _fail(path, where, f"its {role} link {shown!r} does not exist")
            ends[role] = link
        parent, child = ends["parent"], ends["child"]
        if parent == child:
            raise _fail(path, where, f"link '{visible(child)[:60]}' is its own parent (a cycle)")
        if child in parent_joint:
            other = _name(parent_joint[child])
            raise _fail(
                path, where,
                f"link '{visible(child)[:60]}' has two parent joints ('{other}' and "
                f"'{_name(joint)}'): a URDF is a tree",
            )  # fmt: skip
        children[parent].append(joint)
        parent_joint[child] = joint
    roots = [name for name in links if name not in parent_joint]
    if len(roots) > 1:
        shown = ", ".join(f"'{visible(r)[:40]}'" for r in roots[:4])
        more = f" and {len(roots) - 4} more" if len(roots) > 4 else ""
        raise _fail(
            path, "<robot>",
            f"{len(roots)} root links (links no joint has as its child): {shown}{more}; a URDF "
            "is one tree: connect them by joints or remove the ones not used",
        )  # fmt: skip
    reached = set(roots)
    stack = list(roots)
    while stack:
        for joint in children[stack.pop()]:
            child = joint.find("child").get("link")
            reached.add(child)
            stack.append(child)
    if len(reached) < len(links):  # the links left are on, or hang below, a cycle
        start = next(name for name in links if name not in reached)
        raise _fail(path, "<robot>", _cycle(start, parent_joint))
    return children, parent_joint


def _cycle(start: str, parent_joint: dict) -> str:
    """The cycle above `start` (every link has one parent, so following them must loop)."""
    order, seen, link = [], {}, start
    while link not in seen:
        seen[link] = len(order)
        order.append(link)
        link = parent_joint[link].find("parent").get("link")
    loop = order[seen[link]:][::-1]  # parent first
    shown = [f"'{visible(name)[:30]}'" for name in loop[:6]]
    if len(loop) > 6:
        shown.append(f"... ({len(loop)} links)")
    joints = ", ".join(f"'{_name(parent_joint[name])}'" for name in loop[:3])
    return (
        f"the joints form a cycle: links {' -> '.join(shown)} -> '{visible(loop[0])[:30]}' "
        f"(joints {joints}{', ...' if len(loop) > 3 else ''}); a URDF is a tree, fix the "
        "<parent link> of one of them"
    )


# The number attributes `urdf_parser_py` reads (with `float`), and how many numbers each holds:
# checked first, so that a bad one is reported with its element, not as the parser's
# "could not convert string to float" or "Invalid vector length"
_NUMBER_ATTRIBUTES = {
    "origin": {"xyz": 3, "rpy": 3},
    "axis": {"xyz": 3},
    "mass": {"value": 1},
    "inertia": dict.fromkeys(("ixx", "ixy", "ixz", "iyy", "iyz", "izz"), 1),
    "limit": dict.fromkeys(("effort", "velocity", "lower", "upper"), 1),
    "dynamics": dict.fromkeys(("damping", "friction"), 1),
    "safety_controller": dict.fromkeys(
        ("soft_lower_limit", "soft_upper_limit", "k_position", "k_velocity"), 1
    ),
    "calibration": dict.fromkeys(("rising", "falling", "reference_position"), 1),
    "mimic": dict.fromkeys(("multiplier", "offset"), 1),
    "box": {"size": 3},
    "cylinder": dict.fromkeys(("radius", "length"), 1),
    "sphere": {"radius": 1},
    "color": {"rgba": 4},
}
_WORDS = {1: "a number", 3: "3 numbers", 4: "4 numbers"}
# the number attributes the format requires where their element is written (urdf_parser_py
# refuses the others' absence with a message naming no element, or fails on `<axis/>`)
_REQUIRED = {
    "axis": ("xyz",),
    "mass": ("value",),
    "inertia": ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"),
    "box": ("size",),
    "cylinder": ("radius", "length"),
    "sphere": ("radius",),
}


def _check_number_syntax(path: str, root) -> None:
    for tag, attributes in _NUMBER_ATTRIBUTES.items():
        for element in root.iter(tag):
            absent = [key for key in _REQUIRED.get(tag, ()) if element.get(key) is None]
            if absent:
                raise _fail(
                    path, _owner(element, f"<{tag}>"),
                    f"expected the attribute{'s' if len(absent) > 1 else ''} "
                    f"{', '.join(absent)} (the format requires it)",
                )  # fmt: skip
            for key, count in attributes.items():
                value = element.get(key)
                if value is None:
                    continue
                parts = value.split()
                if len(parts) == count and all(_FLOAT.fullmatch(p) for p in parts):
                    continue
                bad = next((p for p in parts if not _FLOAT.fullmatch(p)), None)
                got = _quoted(value)
                if bad is not None and not bad.isascii():  # a look-alike digit: show what it is
                    got = f"{_escaped(value)} (write the ASCII digits 0-9)"
                raise _fail(
                    path, _owner(element, f"<{tag} {key}>"), f"expected {_WORDS[count]}, got {got}"
                )
    for joint in root.iter("joint"):  # the format requires both (urdfdom, urdf_parser_py)
        limit = joint.find("limit")
        if limit is not None and joint.getparent() is root:
            absent = [key for key in ("effort", "velocity") if limit.get(key) is None]
            if absent:
                raise _fail(
                    path, _owner(limit, "<limit>"),
                    f"expected the attribute{'s' if len(absent) > 1 else ''} "
                    f"{' and '.join(absent)} (the format requires effort and velocity)",
                )  # fmt: skip
    mesh_scale = [e for e in root.iter("mesh") if e.get("scale") is not None]
    for element in mesh_scale:  # one number or three
        parts = element.get("scale").split()
        if len(parts) not in (1, 3) or not all(_FLOAT.fullmatch(p) for p in parts):
            raise _fail(
                path, _owner(element, "<mesh scale>"),
                f"expected 1 or 3 numbers, got {_quoted(element.get('scale'))}",
            )  # fmt: skip


# what `float` takes and a URDF writes; `_number` is stricter where the chain needs the value
_FLOAT = re.compile(
    r"[+-]?(?:(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?|inf|nan)", re.IGNORECASE | re.ASCII
)


def _owner(element, what: str) -> str:
    """`line L, joint 'j3' <origin rpy>`: the element's line and the link or joint holding it."""
    owner = element.getparent()
    while owner is not None and owner.tag not in ("link", "joint", "robot"):
        owner = owner.getparent()
    inside = f"{owner.tag} '{_name(owner)}' " if owner is not None and owner.tag != "robot" else ""
    return _line(element, f"{inside}{what}")


def _escaped(text: str) -> str:
    """Non-ASCII characters as escapes, so a look-alike digit shows what it is."""
    return repr(text[:12].encode("ascii", "backslashreplace").decode("ascii"))


def _quoted(text: str) -> str:
    text = visible(str(text))
    return repr(text if len(text) <= 40 else text[:37] + "...")


def _parse_with_urdf_parser_py(path: str, text: str) -> None:
    """The format's own parser reads it too: whatever it refuses is refused."""
    import contextlib
    import io

    from urdf_parser_py.urdf import URDF

    stderr = io.StringIO()
    try:
        with contextlib.redirect_stderr(stderr), contextlib.redirect_stdout(io.StringIO()):
            URDF.from_xml_string(text)
    except Exception as exc:  # noqa: BLE001 - any refusal by the parser is the input's
        shown = visible(" ".join(str(exc).split()))[:200]  # one line, whatever it says
        raise _fail(path, "", f"not a valid URDF ({shown})") from None


def _leaves(base: str, children: dict) -> list[str]:
    out, stack = [], [base]
    while stack:
        link = stack.pop()
        below = [j.find("child").get("link") for j in children[link]]
        if not below:
            out.append(link)
        stack += below
    return sorted(out)


def _moving_path(leaf: str, base: str, parent_joint: dict) -> list:
    """The moving joints between base and the leaf, base first."""
    out, link = [], leaf
    while link != base:
        joint = parent_joint[link]
        if joint.get("type") in MOVING:
            out.append(joint)
        link = joint.find("parent").get("link")
    return out[::-1]


def _default_tip(path: str, base: str, children: dict, parent_joint: dict) -> str:
    """The child link of the last moving joint, when the moving joints below `base` form one
    path: leaves behind fixed joints only (tool0 next to ee_link, a camera) are part of the
    last body, not other tips; two leaves whose moving joints part ways are ambiguous."""
    leaves = _leaves(base, children)
    paths = {leaf: _moving_path(leaf, base, parent_joint) for leaf in leaves}
    moving = [leaf for leaf in leaves if paths[leaf]]
    if not moving:
        raise _fail(path, "<robot>", f"no moving joint below '{visible(base)}'")
    longest = max((paths[leaf] for leaf in moving), key=len)
    apart = [leaf for leaf in moving if paths[leaf] != longest[: len(paths[leaf])]]
    if apart:
        shown = ", ".join(visible(leaf) for leaf in moving[:5])
        raise _fail(
            path, "tip", f"the chain from '{visible(base)}' is ambiguous (leaves {shown}): "
            "write a spec with urdf: {file, base, tip}",
        )  # fmt: skip
    return longest[-1].find("child").get("link")


def _path(path: str, base: str, tip: str, parent_joint: dict) -> list:
    joints, link = [], tip
    while link != base:
        if link not in parent_joint:
            raise _fail(path, "base", f"'{visible(base)}' is not an ancestor of '{visible(tip)}'")
        joint = parent_joint[link]
        joints.append(joint)
        link = joint.find("parent").get("link")
    return list(reversed(joints))


def _segments(path: str, chain: list, links: dict, children: dict, notes: list) -> list[Segment]:
    on_chain = {id(j) for j in chain}
    last_moving = [j for j in chain if j.get("type") != "fixed"][-1:]
    segments: list[Segment] = []
    pending: list[Origin] = []  # fixed origins since the last moving joint
    for joint in chain:
        where = f"joint '{_name(joint)}'"
        origin = _origin(path, where, joint.find("origin"), notes)
        if joint.get("type") == "fixed":
            pending.append(origin)
            continue
        axis_el = joint.find("axis")
        axis = _triple(path, f"{where} <axis>", axis_el.get("xyz") if axis_el is not None else None,
                       "1 0 0")  # fmt: skip
        if all(a == 0 for a in axis):
            raise _fail(path, f"{where} <axis>", "the axis is zero")
        limit = joint.find("limit")
        effort = None
        if limit is not None and limit.get("effort") is not None:
            effort = _number(path, f"{where} <limit effort>", limit.get("effort"))
            effort = effort if effort > 0 else None
        dynamics = joint.find("dynamics")
        damping = friction = None
        if dynamics is not None:
            if dynamics.get("damping") is not None:
                damping = _number(path, f"{where} <dynamics damping>", dynamics.get("damping"))
            if dynamics.get("friction") is not None:
                friction = _number(path, f"{where} <dynamics friction>", dynamics.get("friction"))
            for key, value in (("damping", damping), ("friction", friction)):
                if value is not None and value < 0:
                    raise _fail(path, f"{where} <dynamics {key}>", f"expected >= 0, got {value}")
        child = joint.find("child").get("link")
        last = joint is last_moving[0]
        parts = _body(path, child, (), links, children, on_chain, last, notes)
        if not any(p.inertial is not None and p.inertial.mass > 0 for p in parts):
            raise _fail(
                path, f"link '{visible(child)}'",
                "a moving link with no <inertial> (no mass anywhere in the body it moves): the "
                "dynamics would be singular",
            )  # fmt: skip
        segments.append(
            Segment(
                joint=joint.get("name"),
                kind=MOVING[joint.get("type")],
                placement=(*pending, origin),
                axis=axis,
                effort=effort,
                damping=damping,
                friction=friction,
                parts=parts,
            )
        )
        pending = []
    return segments


def _body(path, link, prefix, links, children, on_chain, last, notes) -> tuple[Part, ...]:
    """`link` and every link fixed to it (off the chain, or the chain's next fixed links), in
    depth-first order; iterative, so a long fixed chain costs no recursion.

    Moving joints hanging off the last body (a gripper's fingers past the tip) are not part of
    the chain: left out, with a note. Off any earlier body they are a branch: an error."""
    parts = [Part(link, prefix, _inertial(path, links[link], notes))]
    # (joint, the path to its parent link): visited in document order, depth first
    stack = [(joint, prefix) for joint in reversed(children[link])]
    while stack:
        joint, prefix = stack.pop()
        if joint.get("type") != "fixed":
            if id(joint) in on_chain:
                continue
            if not last:
                raise _fail(
                    path, f"joint '{_name(joint)}'",
                    "a moving joint off the chain between base and tip (a branch): pdcodegen "
                    "takes serial chains",
                )  # fmt: skip
            notes.append(
                f"joint '{_name(joint)}' past the tip and the links it moves are not modelled "
                "(their mass is not in the last body)"
            )
            continue
        child = joint.find("child").get("link")
        origin = _origin(path, f"joint '{_name(joint)}'", joint.find("origin"), notes)
        path_to_child = (*prefix, origin)
        parts.append(Part(child, path_to_child, _inertial(path, links[child], notes)))
        stack.extend((below, path_to_child) for below in reversed(children[child]))
    return tuple(parts)
