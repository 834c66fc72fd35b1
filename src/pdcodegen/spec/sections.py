"""The section readers of a spec: parameters, links, drives, payload, gains, controller,
simulation, trajectory, references, run-time parameters.

Each takes the `Reader` (which knows the parameters and the file) and the section's YAML node,
and returns the section's part of the data model, or raises the SpecError naming the field.
"""

from __future__ import annotations

import keyword
from typing import Any

import sympy as sp

from ..identifiers import runtime_clash
from ..safe_text import visible
from . import limits, urdf
from .expressions import FUNCTIONS, RESERVED_NAMES, Reader, kind_of, show
from .gain_shapes import GAIN_SHAPES, GainShape
from .model import (
    CLAIM_KINDS,
    JOINT_TYPES,
    KV_ARGUMENTS,
    SHAPE_A,
    SHAPE_X,
    AdaptiveSpec,
    ClaimSpec,
    GainSpec,
    LinkSpec,
    PayloadSpec,
    ReferenceSpec,
    SimulationSpec,
)
from .names import JOINT_SYMBOL, MAX_NAME, PARAMETER_NAME


def model_warnings(r: Reader, kinematics: str, gravity, links) -> list[str]:
    """Allowed values that are usually a mistake (printed as warnings, not errors)."""
    path = r.path
    out = []
    g = [r.resolve(sp.sympify(x)) for x in gravity]
    if kinematics != "planar" and all(x.is_number for x in g):
        gx, gy, gz = (float(x) for x in g)
        if gz > 0 and gz >= max(abs(gx), abs(gy)):
            out.append(
                f"{visible(path)}: gravity [{gx:g}, {gy:g}, {gz:g}] points up (+z): gravity is "
                "the acceleration of free fall, [0, 0, -9.81] in a z-up base frame"
            )
    for i, link in enumerate(links):
        mass = r.resolve(sp.sympify(link.mass))
        if mass.is_number and float(mass) > limits.SUSPICIOUS_LINK_MASS:
            where = (
                f"the body of joint '{visible(link.segment.joint)[:40]}'"
                if link.segment is not None
                else f"links[{i}].mass"
            )
            out.append(
                f"{visible(path)}: {where}: {float(mass):g} kg is heavier than an arm's link "
                f"(above {limits.SUSPICIOUS_LINK_MASS} kg): masses are in kg"
            )
    return out


def read_payload(r: Reader, node: Any, chain: urdf.UrdfChain | None) -> PayloadSpec | None:
    """`payload: {mass, com, inertia, link}`: a rigid payload or tool on the last body."""
    if node is None:
        return None
    optional = {"com", "inertia"} | ({"link"} if chain is not None else set())
    node = r.mapping(node, "payload", {"mass"}, optional)
    link = None
    if chain is not None:
        link = r.text(node["link"], "payload.link") if "link" in node else chain.tip
        rigid = [part.link for part in chain.segments[-1].parts]
        if link not in rigid:
            shown = ", ".join(visible(name) for name in rigid[:8])
            raise r.fail("payload.link", f"{show(link)} is not a link of the last body ({shown})")
    return PayloadSpec(
        mass=r.scalar(node["mass"], "payload.mass", nonnegative=True),
        com=r.vector(node.get("com", [0, 0, 0]), "payload.com", 3),  # type: ignore[arg-type]
        inertia=read_inertia_tensor(
            r, node.get("inertia", {"xx": 0, "yy": 0, "zz": 0}), "payload.inertia"
        ),  # fmt: skip
        link=link,
    )


def read_adaptive(r: Reader, node, n: int) -> AdaptiveSpec | None:
    """controller.adaptive: {lambda: [n > 0], kd: [n > 0], gamma: > 0}."""
    if node is None:
        return None
    where = "controller.adaptive"
    node = r.mapping(node, where, {"lambda", "kd", "gamma"}, set())
    return AdaptiveSpec(
        lam=r.vector(node["lambda"], f"{where}.lambda", n, positive=True),
        kd=r.vector(node["kd"], f"{where}.kd", n, positive=True),
        gamma=r.scalar(node["gamma"], f"{where}.gamma", positive=True),
    )


def read_believed(r: Reader, simulation, runtime, nonnegative) -> dict:
    """simulation.controller_parameters: {run-time parameter: value the controllers use}."""
    if not isinstance(simulation, dict) or "controller_parameters" not in simulation:
        return {}
    where = "simulation.controller_parameters"
    node = simulation["controller_parameters"]
    if not isinstance(node, dict) or not node:
        raise r.fail(where, f"expected a mapping of run-time parameter: value, got {kind_of(node)}")
    by_name = {s.name: s for s in runtime}
    out = {}
    for key, raw in node.items():
        if key not in by_name:
            known = ", ".join(by_name) or "none: the spec has no runtime list"
            raise r.fail(f"{where}.{show(key)}", f"expected a run-time parameter ({known})")
        symbol = by_name[key]
        out[symbol] = r.number(raw, f"{where}.{key}", nonnegative=symbol in nonnegative)
    return out


def _runtime_roles(links, gravity, payload: PayloadSpec | None = None) -> tuple[dict, dict, dict]:
    """Where each parameter symbol enters the model: {symbol: [field, ...]} of the fields whose
    value must stay >= 0 (masses, principal inertias, drives), of the angle fields and of the
    other geometry (lengths, gravity), which the regressor needs as numbers."""
    nonnegative: dict = {}
    angles: dict = {}
    geometry: dict = {}

    def note(target: dict, expr, where: str):
        if expr is None:
            return
        for s in sp.sympify(expr).free_symbols:
            target.setdefault(s, []).append(where)

    for i, link in enumerate(links):
        where = f"links[{i}]"
        note(nonnegative, link.mass, f"{where}.mass")
        note(nonnegative, link.inertia_zz, f"{where}.inertia")
        if link.inertia is not None:
            for k, (r_, c_) in (("xx", (0, 0)), ("yy", (1, 1)), ("zz", (2, 2))):
                note(nonnegative, link.inertia[r_, c_], f"{where}.inertia.{k}")
        for key in ("armature", "viscous", "coulomb", "coulomb_velocity"):
            note(nonnegative, getattr(link, key), f"{where}.{key}")
        for key, label in (("offset", "offset"), ("com_angle", "com.angle"), ("alpha", "alpha"),
                           ("theta", "theta")):  # fmt: skip
            note(angles, getattr(link, key), f"{where}.{label}")
        for key in ("length", "a", "d"):
            note(geometry, getattr(link, key), f"{where}.{key}")
    for i, g in enumerate(gravity):
        note(geometry, g, f"gravity[{i}]")
    if payload is not None:
        note(nonnegative, payload.mass, "payload.mass")
        for k, (r_, c_) in (("xx", (0, 0)), ("yy", (1, 1)), ("zz", (2, 2))):
            note(nonnegative, payload.inertia[r_, c_], f"payload.inertia.{k}")
    return nonnegative, angles, geometry


def read_runtime(r: Reader, node, parameters: dict, links, gravity, regressor: bool, payload=None):
    """`runtime: [name, ...]`: parameters the generated code takes as inputs."""
    if node is None:
        return (), frozenset()
    if not isinstance(node, list) or not node:
        raise r.fail(
            "runtime", f"expected a non-empty list of parameter names, got {kind_of(node)}"
        )
    r.check_count(node, "runtime", limits.MAX_PARAMETERS)
    by_name = {s.name: s for s in parameters}
    nonnegative, angles, geometry = _runtime_roles(links, gravity, payload)
    out: list[sp.Symbol] = []
    for i, name in enumerate(node):
        where = f"runtime[{i}]"
        if not isinstance(name, str) or name not in by_name:
            known = ", ".join(sorted(by_name)[:8]) or "none"
            raise r.fail(where, f"expected the name of a parameter (parameters: {known})")
        symbol = by_name[name]
        if parameters[symbol] is None:
            raise r.fail(where, f"parameter {name!r} has no value: a run-time parameter needs "
                         "one, the generated code's default")  # fmt: skip
        # a C struct field and a Python keyword argument of every generated function
        clash = runtime_clash(name)
        if clash:
            raise r.fail(where, f"{name!r} is {clash}; rename the parameter")
        if symbol in out:
            raise r.fail(where, f"{name!r} is listed twice")
        if symbol in angles:
            raise r.fail(where, f"{name!r} sets an angle ({angles[symbol][0]}); a run-time "
                         "parameter may set masses, lengths, centres of mass, inertias, gravity "
                         "and drives, not a constant angle of the geometry")  # fmt: skip
        if regressor and symbol in geometry:
            raise r.fail(where, f"{name!r} sets {geometry[symbol][0]}; with the regressor (or "
                         "the adaptive law) a run-time parameter may set masses, centres of "
                         "mass, inertias and drives only: Y is built for one geometry")  # fmt: skip
        if symbol in nonnegative and sp.sympify(parameters[symbol]) < 0:
            raise r.fail(where, f"{name!r} sets {nonnegative[symbol][0]}, so it must be >= 0, "
                         f"but its value is {parameters[symbol]}")  # fmt: skip
        out.append(symbol)
    chosen = frozenset(s for s in out if s in nonnegative)
    _check_denominators(r, links, gravity, parameters, out, chosen)
    return tuple(out), chosen


def _check_denominators(r: Reader, links, gravity, parameters: dict, runtime, nonnegative):
    """A run-time parameter may enter a denominator (a payload's mass in a combined centre of
    mass, m3 c / (m3 + mp)) only where the denominator cannot vanish for any admissible value
    (>= 0 for a mass, an inertia or a drive, any real otherwise): the generated code divides
    by it at run time and the proofs hold where it is nonzero."""
    admissible = {s: sp.Dummy(s.name, nonnegative=True) if s in nonnegative else
                  sp.Dummy(s.name, real=True) for s in runtime}  # fmt: skip
    values = {s: v for s, v in parameters.items() if s not in admissible and v is not None}
    fields = [(f"gravity[{i}]", g) for i, g in enumerate(gravity)]
    for i, link in enumerate(links):
        for key in ("mass", "length", "com_distance", "inertia_zz", "a", "d", "armature",
                    "viscous", "coulomb", "coulomb_velocity"):  # fmt: skip
            fields.append((f"links[{i}].{key.replace('_distance', '.distance')}",
                           getattr(link, key)))  # fmt: skip
        fields += [(f"links[{i}].com[{k}]", c) for k, c in enumerate(link.com or ())]
        if link.inertia is not None:
            fields += [(f"links[{i}].inertia", e) for e in link.inertia]
    for where, expr in fields:
        if expr is None or not (sp.sympify(expr).free_symbols & set(admissible)):
            continue
        for power in sp.sympify(expr).atoms(sp.Pow):
            base = power.base
            if not (power.exp.is_negative and base.free_symbols & set(admissible)):
                continue
            at = sp.sympify(base).xreplace(values).xreplace(admissible)
            if not (at.is_positive or at.is_negative):
                names = ", ".join(sorted(s.name for s in base.free_symbols & set(admissible)))
                raise r.fail(where, f"the denominator {sp.sstr(base)} may be 0 for an "
                             f"admissible value of the run-time parameter(s) {names} (masses, "
                             "inertias and drives >= 0, others any real); write the expression "
                             "so that it cannot (m3 + mp with m3 > 0)")  # fmt: skip


def read_parameters(
    node: Any, path: str
) -> tuple[dict[sp.Symbol, sp.Expr | None], dict[str, sp.Symbol]]:
    r = Reader(path, {})
    if not isinstance(node, dict):
        raise r.fail("parameters", f"expected a mapping of name: value, got {kind_of(node)}")
    r.check_count(node, "parameters", limits.MAX_PARAMETERS)
    symbols: dict[str, sp.Symbol] = {}
    values: dict[sp.Symbol, sp.Expr | None] = {}
    for key in node:
        where = f"parameters.{key}"
        if (
            not isinstance(key, str)
            or len(key) > MAX_NAME
            or not PARAMETER_NAME.fullmatch(key)
            or key in RESERVED_NAMES
            or key in FUNCTIONS
            or keyword.iskeyword(key)
            or JOINT_SYMBOL.fullmatch(key)  # q1, c1, q_d1, kp1: the derivation's
        ):
            raise r.fail(
                where,
                "expected a parameter name (letters, digits, _; not a reserved name: "
                "t, pi, E, I, S, N, O, Q, a function, a Python keyword, q1, dq1, s1, c1, "
                "q_d1, kp1, ...)",
            )
        symbols[key] = sp.Symbol(key, real=True)
    for key, raw in node.items():
        sym = symbols[key]
        if raw is None:
            values[sym] = None  # stays symbolic: derivation works, code generation asks for a value
            continue
        # a parameter's value may itself carry an angle unit; it may not refer to other parameters
        reader = Reader(path, {}, parameter_names=frozenset(symbols))
        values[sym] = reader.scalar(raw, f"parameters.{key}", angle=True)
    return values, symbols


DRIVE_FIELDS = ("armature", "viscous", "coulomb", "coulomb_velocity")


def read_drive(r: Reader, node: dict, where: str, defaults: dict | None = None) -> dict:
    """The optional drive fields of one joint: armature, viscous, coulomb, coulomb_velocity."""
    out = dict(defaults or {})
    for key in ("armature", "viscous", "coulomb"):
        if key in node:
            out[key] = r.scalar(node[key], f"{where}.{key}", nonnegative=True)
    if "coulomb_velocity" in node:
        out["coulomb_velocity"] = r.scalar(
            node["coulomb_velocity"], f"{where}.coulomb_velocity", positive=True
        )
    return out


def read_link(r: Reader, node: Any, where: str, kinematics: str, index: int) -> LinkSpec:
    common_required = {"joint", "mass", "com", "inertia"}
    optional = {"name", *DRIVE_FIELDS}
    if kinematics == "planar":
        node = r.mapping(node, where, common_required | {"length"}, optional | {"offset"})
    else:
        node = r.mapping(node, where, common_required | {"a", "alpha", "d"}, optional | {"theta"})
    name = r.identifier(
        node.get("name", f"link{index + 1}"), f"{where}.name", PARAMETER_NAME, "an identifier"
    )
    joint = r.choice(node["joint"], f"{where}.joint", JOINT_TYPES)
    mass = r.scalar(node["mass"], f"{where}.mass", nonnegative=True)
    drive = read_drive(r, node, where)

    if kinematics == "planar":
        com = r.mapping(node["com"], f"{where}.com", {"distance"}, {"angle"})
        inertia_zz = r.scalar(node["inertia"], f"{where}.inertia", nonnegative=True)
        return LinkSpec(
            name=name,
            joint=joint,
            mass=mass,
            length=r.scalar(node["length"], f"{where}.length"),
            offset=r.scalar(node.get("offset", 0), f"{where}.offset", angle=True, turn_check=True),
            com_distance=r.scalar(com["distance"], f"{where}.com.distance"),
            com_angle=r.scalar(
                com.get("angle", 0), f"{where}.com.angle", angle=True, turn_check=True
            ),
            inertia_zz=inertia_zz,
            **drive,
        )

    com3 = r.vector(node["com"], f"{where}.com", 3)
    inertia = read_inertia_tensor(r, node["inertia"], f"{where}.inertia")
    return LinkSpec(
        name=name,
        joint=joint,
        mass=mass,
        a=r.scalar(node["a"], f"{where}.a"),
        alpha=r.scalar(node["alpha"], f"{where}.alpha", angle=True, turn_check=True),
        d=r.scalar(node["d"], f"{where}.d"),
        theta=r.scalar(node.get("theta", 0), f"{where}.theta", angle=True, turn_check=True),
        com=com3,  # type: ignore[arg-type]
        inertia=inertia,
        **drive,
    )


def read_inertia_tensor(r: Reader, node: Any, where: str) -> sp.Matrix:
    """A centroidal inertia tensor: a 3x3 list or {xx, yy, zz, xy, xz, yz}; symmetric and PSD."""
    if isinstance(node, dict):
        node = r.mapping(node, where, {"xx", "yy", "zz"}, {"xy", "xz", "yz"})
        get = {
            k: r.scalar(node.get(k, 0), f"{where}.{k}")
            for k in ("xx", "yy", "zz", "xy", "xz", "yz")
        }
        tensor = sp.Matrix(
            [
                [get["xx"], get["xy"], get["xz"]],
                [get["xy"], get["yy"], get["yz"]],
                [get["xz"], get["yz"], get["zz"]],
            ]
        )
    else:
        tensor = r.matrix(node, where, 3, 3)
        for i in range(3):
            for j in range(i + 1, 3):
                if sp.simplify(tensor[i, j] - tensor[j, i]) != 0:
                    raise r.fail(
                        f"{where}[{i}][{j}]",
                        f"inertia tensor must be symmetric: [{i}][{j}] = {tensor[i, j]} but "
                        f"[{j}][{i}] = {tensor[j, i]}",
                    )
    tensor_values = r.resolve(tensor)
    if all(v.is_number for v in tensor_values):
        # Sylvester's criterion for semi-definiteness needs all principal minors, not leading ones
        for rows in ((0,), (1,), (2,), (0, 1), (0, 2), (1, 2), (0, 1, 2)):
            minor = tensor_values.extract(list(rows), list(rows)).det()
            if minor < 0:
                raise r.fail(
                    where,
                    "inertia tensor must be positive semi-definite "
                    f"(principal minor over axes {rows} is {sp.N(minor, 6)})",
                )
    return tensor


def read_gain_shapes(path: str, node: Any) -> dict[str, GainShape]:
    """Shapes k(x) = K * factor(x, a) written in the spec; the proof stage checks them all."""
    r = Reader(path, {"x": SHAPE_X, "a": SHAPE_A})
    if not isinstance(node, dict):
        raise r.fail("gain_shapes", f"expected a mapping of name: shape, got {kind_of(node)}")
    r.check_count(node, "gain_shapes", limits.MAX_GAIN_SHAPES)
    shapes = {}
    for name, body in node.items():
        where = f"gain_shapes.{name}"
        if (
            not isinstance(name, str)
            or len(name) > MAX_NAME
            or not PARAMETER_NAME.fullmatch(name)
            or name in GAIN_SHAPES
        ):
            raise r.fail(
                where,
                "expected a new shape name (an identifier, not a built-in shape: "
                f"{', '.join(sorted(GAIN_SHAPES))})",
            )
        body = r.mapping(body, where, {"factor"}, {"description"})
        if not isinstance(body["factor"], str):
            raise r.fail(
                f"{where}.factor", "expected an expression of x and a, e.g. '1/(a + x**2)'"
            )
        factor = r.scalar(body["factor"], f"{where}.factor")
        description = r.free_text(
            body.get("description", f"k(x) = K * ({factor})"), f"{where}.description"
        )
        shapes[name] = GainShape(
            name=name,
            description=description,
            factor=lambda x, a, f=factor: f.xreplace({SHAPE_X: x, SHAPE_A: a}),
            uses_parameter=factor.has(SHAPE_A),
        )
    return shapes


def _read_gains(
    r: Reader, node: Any, where: str, n: int, nonlinear: bool, shapes: tuple[str, ...]
) -> GainSpec:
    if nonlinear:
        node = r.mapping(
            node, where, {"kp", "kv", "alpha", "beta"}, {"kp_shape", "kv_shape", "kv_argument"}
        )
    else:
        node = r.mapping(node, where, {"kp", "kv"}, set())
    kp = r.vector(node["kp"], f"{where}.kp", n, positive=True)
    kv = r.vector(node["kv"], f"{where}.kv", n, positive=True)
    if not nonlinear:
        return GainSpec(kp=kp, kv=kv)
    return GainSpec(
        kp=kp,
        kv=kv,
        kp_shape=r.choice(node.get("kp_shape", "inverse_abs"), f"{where}.kp_shape", shapes),
        kv_shape=r.choice(node.get("kv_shape", "inverse_abs"), f"{where}.kv_shape", shapes),
        alpha=r.vector(node["alpha"], f"{where}.alpha", n, positive=True),
        beta=r.vector(node["beta"], f"{where}.beta", n, positive=True),
        kv_argument=r.choice(node.get("kv_argument", "de"), f"{where}.kv_argument", KV_ARGUMENTS),
    )


# the laws whose gains a spec may give: section -> whether it has shapes and alpha, beta
GAIN_SECTIONS = {"linear": False, "nonlinear": True, "computed_torque": False, "pd_gravity": False}


def read_controller(
    r: Reader, node: Any, n: int, shapes: tuple[str, ...]
) -> tuple[dict[str, GainSpec], bool]:
    """The gains of each law, and whether the laws feed friction forward (default: yes)."""
    node = r.mapping(
        node, "controller", set(), {*GAIN_SECTIONS, "friction_feedforward", "adaptive"}
    )
    friction_feedforward = r.flag(node, "friction_feedforward", default=True, where="controller")
    out: dict[str, GainSpec] = {}
    for section, shaped in GAIN_SECTIONS.items():
        if section in node:
            out[section] = _read_gains(r, node[section], f"controller.{section}", n, shaped, shapes)
    return out, friction_feedforward


def read_simulation(r: Reader, node: Any, revolute: tuple[bool, ...]) -> SimulationSpec:
    n = len(revolute)
    node = r.mapping(
        node, "simulation", {"t_final"}, {"q0", "dq0", "rate_hz", "claims", "controller_parameters"}
    )
    zeros = [0] * n
    claims_node = node.get("claims", [])
    if not isinstance(claims_node, list):
        raise r.fail("simulation.claims", f"expected a list, got {kind_of(claims_node)}")
    r.check_count(claims_node, "simulation.claims", limits.MAX_CLAIMS)
    claims = []
    for i, c in enumerate(claims_node):
        where = f"simulation.claims[{i}]"
        c = r.mapping(
            c, where, {"controller", "source", "text", "kind"}, {"joint", "settling_time"}
        )
        kind = r.choice(c["kind"], f"{where}.kind", CLAIM_KINDS)
        if kind == "settling" and ("settling_time" not in c or "joint" not in c):
            raise r.fail(where, "a settling claim needs 'joint' and 'settling_time'")
        joint = c.get("joint")
        if joint is not None and (
            isinstance(joint, bool) or not isinstance(joint, int) or not 1 <= joint <= n
        ):
            raise r.fail(
                f"{where}.joint", f"expected a joint number from 1 to {n}, got {show(joint)}"
            )
        claims.append(
            ClaimSpec(
                controller=r.choice(
                    c["controller"], f"{where}.controller", ("linear", "nonlinear")
                ),
                source=r.free_text(c["source"], f"{where}.source"),
                text=r.free_text(c["text"], f"{where}.text"),
                kind=kind,
                joint=joint,
                settling_time=(
                    r.number(c["settling_time"], f"{where}.settling_time", positive=True)
                    if "settling_time" in c
                    else None
                ),
            )
        )
    t_final = r.scalar(node["t_final"], "simulation.t_final", positive=True)
    rate_hz = r.scalar(node.get("rate_hz", 1000), "simulation.rate_hz", positive=True)
    _check_simulation_steps(r, t_final, rate_hz)
    return SimulationSpec(
        t_final=t_final,
        q0=_read_positions(r, node.get("q0", zeros), "simulation.q0", revolute),
        dq0=r.vector(node.get("dq0", zeros), "simulation.dq0", n),
        rate_hz=rate_hz,
        claims=tuple(claims),
    )


def read_trajectory(r: Reader, node: Any, revolute: tuple[bool, ...]) -> tuple:
    """q_d(t), one expression of t per joint; angles (units allowed) for revolute joints."""
    return _per_joint(r, node, "trajectory.q_d", revolute, allow_time=True)


def _read_positions(r: Reader, node: Any, where: str, revolute: tuple[bool, ...]) -> tuple:
    """Joint positions: angles (units allowed, a full turn at most without one) or lengths."""
    return _per_joint(r, node, where, revolute, turn_check=True)


def _per_joint(
    r: Reader,
    node: Any,
    where: str,
    revolute: tuple[bool, ...],
    *,
    allow_time: bool = False,
    turn_check: bool = False,
) -> tuple:
    """One scalar per joint, an angle where the joint is revolute (`turn_check`: at most a full
    turn without a unit, for revolute joints)."""
    if not isinstance(node, list):
        raise r.fail(where, f"expected a list, got {kind_of(node)}")
    if len(node) != len(revolute):
        raise r.fail(where, f"expected {len(revolute)} entries, got {len(node)}")
    return tuple(
        r.scalar(
            v, f"{where}[{i}]", angle=rot, allow_time=allow_time, turn_check=turn_check and rot
        )
        for i, (v, rot) in enumerate(zip(node, revolute, strict=True))
    )


def _check_simulation_steps(r: Reader, t_final: sp.Expr, rate_hz: sp.Expr) -> None:
    """Memory and time of `simulate` grow with t_final * rate_hz (limits.MAX_SIMULATION_STEPS)."""
    t_value, rate_value = r.resolve(t_final), r.resolve(rate_hz)
    if not (t_value.is_number and rate_value.is_number):
        return  # a symbolic parameter: `simulate` asks for its value
    if float(rate_value) > limits.MAX_RATE_HZ:
        raise r.fail(
            "simulation.rate_hz", f"expected at most {limits.MAX_RATE_HZ:g} Hz, got {rate_value}"
        )
    problem = limits.simulation_steps_problem(float(t_value), float(rate_value))
    if problem:
        raise r.fail("simulation.t_final", problem)


def read_references(r: Reader, tree: dict, n: int) -> tuple[ReferenceSpec, ...]:
    if "reference" in tree and "references" in tree:
        raise r.fail("references", "give either 'reference' or 'references', not both")
    if "reference" in tree:
        nodes = [("reference", tree["reference"])]
    elif "references" in tree:
        if not isinstance(tree["references"], list):
            raise r.fail("references", f"expected a list, got {kind_of(tree['references'])}")
        r.check_count(tree["references"], "references", limits.MAX_REFERENCES)
        nodes = [(f"references[{i}]", v) for i, v in enumerate(tree["references"])]
    else:
        return ()
    q = tuple(sp.Symbol(f"q{i + 1}", real=True) for i in range(n))
    dq = tuple(sp.Symbol(f"dq{i + 1}", real=True) for i in range(n))
    out = []
    for where, node in nodes:
        node = r.mapping(
            node,
            where,
            {"source"},
            {"tolerance", "mass_matrix", "coriolis_matrix", "gravity_vector", "symbolic"},
        )
        symbolic = node.get("symbolic", False)
        if not isinstance(symbolic, bool):
            raise r.fail(f"{where}.symbolic", f"expected true or false, got {kind_of(symbolic)}")
        mats: dict[str, sp.Matrix | None] = {}
        for key, is_vector, variables in (
            ("mass_matrix", False, q),
            ("coriolis_matrix", False, q + dq),
            ("gravity_vector", True, q),
        ):
            if key not in node:
                mats[key] = None
            elif is_vector:
                mats[key] = sp.Matrix(r.vector(node[key], f"{where}.{key}", n, allow_q=variables))
            else:
                mats[key] = r.matrix(node[key], f"{where}.{key}", n, n, allow_q=variables)
        out.append(
            ReferenceSpec(
                source=r.free_text(node["source"], f"{where}.source"),
                tolerance=r.number(
                    node.get("tolerance", 0), f"{where}.tolerance", nonnegative=True
                ),
                symbolic=symbolic,
                **mats,
            )
        )
    return tuple(out)
