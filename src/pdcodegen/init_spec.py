"""`pdcodegen init`: a complete first spec (gains, trajectory, simulation) for a URDF robot.

The spec names the URDF (`urdf: {file, base, tip}`) and adds what a URDF lacks, each value
sized from the robot's own model (the chain pdcodegen builds from the file) and explained in a
YAML comment saying what to check:

- a trajectory: per joint a small sinusoid about the middle of its `<limit lower upper>`
  range, with its speed within half the joint's `<limit velocity>`;
- gains: per joint from the inertia it sees with the others held, M_ii, at its smallest along
  that motion (the lesson of the Kinova Gen3 spec: gains from the largest M_ii anywhere, of a
  stretched-out arm, made its 1 kHz zero-order-hold loop diverge near its upright pose),
  kp = ω² I, kv = 2ζω I, for critically damped ω = 10 rad/s, ω lowered until the loop sampled
  at 1 kHz is stable with a margin at every configuration along the motion (frozen M(q):
  h |eig(M⁻¹Kv)|, h² |eig(M⁻¹Kp)| and the discrete loop's spectral radius);
- the simulation: long enough for the slowest frozen-configuration mode to decay, at 1 kHz,
  from q_d(0) plus a small error;
- torque limits from the file's `<limit effort>` when every joint has one, and every joint's
  drive (armature 0, friction from `<dynamics>` unless it is too stiff for the 1 kHz step).

Every value from the file (names, paths) reaches the YAML through `yaml.safe_dump` only; the
comments hold numbers and joint indices, never the file's free text. The text is deterministic
(same file, same options -> same bytes), and it is read back with the spec reader before it is
returned: what `init` writes is valid input.
"""

from __future__ import annotations

import math
import os
import tempfile
import textwrap
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from .control.pdplus import LINEAR, NONLINEAR
from .errors import PdcodegenError, SpecError
from .model import build_model
from .model.recursive import FloatAlgebra, crba, passivity_rnea
from .safe_text import check_free_text, visible
from .spec import load_spec, parse_spec, urdf
from .spec.limits import UNLIMITED_TORQUE
from .spec.names import MAX_NAME, ROBOT_NAME

RATE_HZ = 1000  # the firmware loop the gains are sized for (simulation.rate_hz)
BANDWIDTH = 10.0  # rad/s: target natural frequency of each joint's error dynamics
DAMPING = 1.0  # critically damped
PERIOD = 4  # s, of the desired sinusoids (q_d uses pi*t/2)
SAMPLES = 48  # configurations along one period of q_d(t) the sizing looks at
AMPLITUDE_FRACTION = 0.25  # of the half range between the joint limits
AMPLITUDE_MAX = {"revolute": 0.3, "prismatic": 0.05}  # rad, m
VELOCITY_FRACTION = 0.5  # of <limit velocity>
INITIAL_ERROR = {"revolute": 0.05, "prismatic": 0.005}  # rad, m: q0 - q_d(0)
# The sampled loop is taken as faithful when h |eig(M^-1 Kv)| and h^2 |eig(M^-1 Kp)| stay below
# these at every configuration along the motion (the Kinova spec's loop diverged at 9.5, and is
# kept at 0.12); the discrete loop's spectral radius must also be below 1.
MAX_H_KV = 0.2
MAX_H2_KP = 0.01
DECAY = 12.0  # t_final covers DECAY time constants of the slowest mode (e^-12 ~ 6e-6)
T_FINAL_MAX = 60
STIFF_H_RATE = 0.5  # friction kept when h (b + c/w) / I stays below this (RK4 at 1 kHz)
GAIN_DIGITS = 2  # significant digits of the written gains
COMMENT_WIDTH = 94


class InitError(PdcodegenError):
    """`init` cannot write what was asked (exit 2)."""


@dataclass(frozen=True)
class JointLimits:
    """A moving joint's `<limit>`: None where the file gives no bound (continuous joints)."""

    lower: float | None
    upper: float | None
    velocity: float | None


@dataclass(frozen=True)
class InitResult:
    """The spec's text and what the console should say about it."""

    text: str
    notes: tuple[str, ...]


def _decimal(x: float, digits: int) -> str:
    """`x` to `digits` significant digits as a plain decimal (the spec's expressions read it)."""
    if x == 0:
        return "0"
    return np.format_float_positional(x, precision=digits, unique=True, fractional=False, trim="-")


def _rounded(x: float, digits: int = GAIN_DIGITS) -> float:
    return float(f"{x:.{digits}g}")


def joint_limits(path: str, data: bytes, joints: list[str]) -> list[JointLimits]:
    """The `<limit lower upper velocity>` of the named joints (the URDF was read and checked by
    the spec reader already; this takes the numbers it does not keep)."""
    root = urdf._xml_root(path, urdf._checked_text(path, data))
    by_name = {j.get("name"): j for j in root.findall("joint")}
    out = []
    for name in joints:
        joint = by_name[name]
        where = f"joint '{visible(name)[:80]}' <limit>"
        limit = joint.find("limit")

        def number(key, limit=limit, where=where):
            if limit is None or limit.get(key) is None:
                return None
            return float(urdf._number(path, f"{where} {key}", limit.get(key)))

        lower, upper, velocity = number("lower"), number("upper"), number("velocity")
        if joint.get("type") == "continuous":
            lower = upper = None
        elif lower is not None or upper is not None:
            lower, upper = lower or 0.0, upper or 0.0  # URDF's defaults
            if lower > upper:
                raise SpecError(path, where, f"lower {lower:g} is above upper {upper:g}")
        out.append(JointLimits(lower, upper, velocity if velocity and velocity > 0 else None))
    return out


@dataclass(frozen=True)
class _Motion:
    center: tuple[float, ...]
    amplitude: tuple[float, ...]
    use_cos: tuple[bool, ...]

    def expressions(self) -> list[str]:
        out = []
        for c, a, cos in zip(self.center, self.amplitude, self.use_cos, strict=True):
            wave = f"{_decimal(a, 3)}*{'cos' if cos else 'sin'}(pi*t/2)" if a else ""
            if c and wave:
                out.append(f"{_decimal(c, 4)} + {wave}")
            else:
                out.append(wave or _decimal(c, 4))
        return out

    def at(self, t: np.ndarray):
        """q_d, dq_d, ddq_d at the times t (rows), as the written expressions give them."""
        w = 2 * math.pi / PERIOD
        c = np.array([float(_decimal(x, 4)) for x in self.center])
        a = np.array([float(_decimal(x, 3)) for x in self.amplitude])
        cos = np.array(self.use_cos)
        phase = np.where(cos, math.pi / 2, 0.0)  # cos(x) = sin(x + pi/2)
        arg = w * t[:, None] + phase
        return c + a * np.sin(arg), a * w * np.cos(arg), -a * w * w * np.sin(arg)


def _motion(kinds: list[str], lims: list[JointLimits]) -> _Motion:
    centers, amplitudes = [], []
    speed = 2 * math.pi / PERIOD
    for kind, lim in zip(kinds, lims, strict=True):
        amplitude = AMPLITUDE_MAX[kind]
        center = 0.0
        if lim.lower is not None:
            center = (lim.lower + lim.upper) / 2
            amplitude = min(amplitude, AMPLITUDE_FRACTION * (lim.upper - lim.lower) / 2)
        if lim.velocity is not None:
            amplitude = min(amplitude, VELOCITY_FRACTION * lim.velocity / speed)
        centers.append(center)
        amplitudes.append(float(_decimal(amplitude, 3)) if amplitude > 0 else 0.0)
    return _Motion(tuple(centers), tuple(amplitudes), tuple(i % 2 == 1 for i in range(len(kinds))))


def _initial_position(kinds, lims, q_d0) -> list[float]:
    out = []
    for kind, lim, q in zip(kinds, lims, q_d0, strict=True):
        error = INITIAL_ERROR[kind]
        if lim.lower is not None:
            error = min(error, 0.1 * (lim.upper - lim.lower) / 2)
            if q + error > lim.upper:
                error = -error
        out.append(float(_decimal(q + error, 4)))
    return out


@dataclass(frozen=True)
class _Sizing:
    inertia: np.ndarray  # per joint, the smallest M_ii along the motion
    largest: np.ndarray  # per joint, the largest M_ii along the motion
    omega: float
    kp: tuple[float, ...]
    kv: tuple[float, ...]
    h_kv: float  # largest h |eig(M^-1 Kv)| along the motion
    h2_kp: float
    radius: float  # largest spectral radius of the sampled loop
    slowest: float  # smallest decay rate of the continuous loop, 1/s


def _gains(masses: list[np.ndarray], h: float) -> _Sizing:
    inverses = [np.linalg.inv(m) for m in masses]
    inertia = np.min([np.diag(m) for m in masses], axis=0)
    largest = np.max([np.diag(m) for m in masses], axis=0)
    n = len(inertia)
    omega = BANDWIDTH
    while True:
        kp = tuple(_rounded(omega**2 * i) for i in inertia)
        kv = tuple(_rounded(2 * DAMPING * omega * i) for i in inertia)
        h_kv = h2_kp = radius = 0.0
        slowest = math.inf
        for mi in inverses:
            a_kp, a_kv = mi @ np.diag(kp), mi @ np.diag(kv)
            h_kv = max(h_kv, h * max(abs(np.linalg.eigvals(a_kv))))
            h2_kp = max(h2_kp, h * h * max(abs(np.linalg.eigvals(a_kp))))
            eye, zero = np.eye(n), np.zeros((n, n))
            continuous = np.block([[zero, eye], [-a_kp, -a_kv]])
            slowest = min(slowest, -max(np.linalg.eigvals(continuous).real))
            # torque held over each step h: e+ = (A_d - B_d K) e, with A_d, B_d exact for the
            # frozen double integrator M e'' = tau
            a_d = np.block([[eye, h * eye], [zero, eye]])
            b_d = np.vstack([h * h / 2 * mi, h * mi])
            sampled = a_d - b_d @ np.hstack([np.diag(kp), np.diag(kv)])
            radius = max(radius, max(abs(np.linalg.eigvals(sampled))))
        if h_kv <= MAX_H_KV and h2_kp <= MAX_H2_KP and radius < 1 and slowest > 0:
            return _Sizing(inertia, largest, omega, kp, kv, h_kv, h2_kp, radius, slowest)
        omega *= 0.8
        if omega < 1e-3:
            raise PdcodegenError(
                "init: no gains keep the sampled loop stable along the motion (a singular mass "
                "matrix?)"
            )


class _Dumper(yaml.SafeDumper):
    """safe_dump, but any string that is not plain printable ASCII is double-quoted with
    escapes (a name holding a newline or a `#` stays one readable, exact line), vectors and
    `_Flow` mappings on one line, and no anchors."""

    def ignore_aliases(self, data) -> bool:
        return True


class _Flow(dict):
    """A mapping written on one line: `{armature: 0, viscous: 0}`."""


def _represent_str(dumper: yaml.SafeDumper, value: str):
    plain = all(" " <= ch <= "~" for ch in value)
    return dumper.represent_scalar("tag:yaml.org,2002:str", value, style=None if plain else '"')


def _represent_list(dumper: yaml.SafeDumper, value: list):
    flat = all(not isinstance(x, (list, dict)) for x in value)  # a vector: one line
    return dumper.represent_sequence("tag:yaml.org,2002:seq", value, flow_style=flat)


def _represent_flow(dumper: yaml.SafeDumper, value: _Flow):
    return dumper.represent_mapping("tag:yaml.org,2002:map", dict(value), flow_style=True)


def _represent_float(dumper: yaml.SafeDumper, value: float):
    if value.is_integer() and abs(value) < 1e15:  # 150, not 150.0
        return dumper.represent_int(int(value))
    return yaml.SafeDumper.represent_float(dumper, value)


_Dumper.add_representer(str, _represent_str)
_Dumper.add_representer(list, _represent_list)
_Dumper.add_representer(_Flow, _represent_flow)
_Dumper.add_representer(float, _represent_float)


def _dump(tree: dict) -> str:
    return yaml.dump(
        tree, Dumper=_Dumper, default_flow_style=False, sort_keys=False, allow_unicode=False,
        width=96,
    )  # fmt: skip


def _comment(*paragraphs: str) -> str:
    """Comment lines: each paragraph wrapped to the width of the YAML, "" an empty line."""
    out = []
    for paragraph in paragraphs:
        out += textwrap.wrap(paragraph, COMMENT_WIDTH) or [""]
    return "".join(f"# {line}".rstrip() + "\n" for line in out)


def urdf_reference(urdf_path: Path, spec_path: Path | None) -> str:
    """How the spec names its URDF: relative to the spec's folder when the file lies inside it
    (also through links, as the reader requires), else absolute. Printing to stdout, the spec's
    folder is taken to be the current one (`pdcodegen init robot.urdf > robot.yaml`)."""
    folder = (spec_path.parent if spec_path is not None else Path(".")).absolute()
    target = urdf_path.absolute()
    try:
        relative = target.relative_to(folder)
        if (folder / relative).resolve().is_relative_to(folder.resolve()):
            return relative.as_posix()
    except ValueError:
        pass
    return target.resolve().as_posix()


def init_spec(
    urdf_path: str | Path,
    base: str | None = None,
    tip: str | None = None,
    spec_path: str | Path | None = None,
) -> InitResult:
    """The text of a complete spec for the URDF `urdf_path` (chain from `base` to `tip`), to be
    written at `spec_path` (None: printed; the spec then sits in the current folder)."""
    urdf_path = Path(urdf_path)
    where = str(urdf_path)
    suffix = urdf_path.suffix.lower()
    if suffix in (".xml", ".mjcf"):
        raise SpecError(where, "", "MJCF (.xml) input is not supported yet; give a .urdf")
    if suffix != ".urdf":
        raise SpecError(where, "", f"expected a .urdf file, got {visible(suffix or 'no suffix')}")
    robot = load_spec(urdf_path, base=base, tip=tip)
    data = urdf_path.read_bytes()
    # every <dynamics> value as the file gives it: the spec writes them out for the user to
    # check (the reader's default takes none of them, urdf.Dynamics)
    chain_ends = urdf.read_urdf(where, data, base, tip, dynamics=urdf.Dynamics.ALL)
    segments = chain_ends.segments
    kinds = [s.kind for s in segments]
    n = len(kinds)
    lims = joint_limits(where, data, [s.joint for s in segments])
    chain = build_model(robot).chain
    h = 1.0 / RATE_HZ

    motion = _motion(kinds, lims)
    t = np.arange(SAMPLES) * (PERIOD / SAMPLES)
    q_d, dq_d, ddq_d = motion.at(t)
    masses = [np.array(crba(FloatAlgebra(chain, q)), dtype=float) for q in q_d]
    sizing = _gains(masses, h)

    # friction from <dynamics>, unless the 1 kHz step cannot integrate it
    drives, notes = {}, []
    stiff = []
    for i, (segment, link) in enumerate(zip(segments, robot.links, strict=True)):
        viscous, coulomb = float(segment.damping or 0), float(segment.friction or 0)
        width = float(link.coulomb_velocity)
        rate = (viscous + coulomb / width) / sizing.inertia[i]
        if h * rate > STIFF_H_RATE:
            stiff.append((i + 1, viscous, coulomb, rate))
            viscous = coulomb = 0.0
        drives[segment.joint] = _Flow(armature=0, viscous=viscous, coulomb=coulomb)

    # the feed-forward along the motion against the torque limits
    efforts = robot.torque_limits
    if efforts is not None and any(float(e) >= UNLIMITED_TORQUE for e in efforts):
        efforts = None  # a joint without <limit effort>: no torque_limits section (said below)
    feedforward = np.zeros(n)
    for q, dq, ddq in zip(q_d, dq_d, ddq_d, strict=True):
        alg = FloatAlgebra(chain, q)
        tau = np.array(passivity_rnea(alg, list(dq), list(dq), list(ddq)), dtype=float)
        feedforward = np.maximum(feedforward, abs(tau))
    q0 = _initial_position(kinds, lims, q_d[0])
    t_final = int(min(T_FINAL_MAX, max(PERIOD, math.ceil(DECAY / sizing.slowest))))
    over = []
    if efforts is not None:
        limit = np.array([float(e) for e in efforts])
        over = [i + 1 for i in range(n) if feedforward[i] > 0.8 * limit[i]]

    name = urdf.c_identifier(chain_ends.robot) or urdf.c_identifier(urdf_path.stem) or "robot"
    if not ROBOT_NAME.fullmatch(name) or len(name) > MAX_NAME:
        name = "robot"
    description = f"{chain_ends.robot} from {urdf_path.name}, written by pdcodegen init"
    if check_free_text(description):
        description = "a robot from a URDF, written by pdcodegen init"
    reference = urdf_reference(urdf_path, Path(spec_path) if spec_path is not None else None)

    unit = {"revolute": "rad", "prismatic": "m"}
    force = {"revolute": "N m", "prismatic": "N"}

    def listed(values, fmt="{:.3g}") -> str:
        return ", ".join(fmt.format(v) for v in values)

    text = _comment(
        "A first spec written by `pdcodegen init` from a URDF. Every value below is a starting "
        "point sized from the file's own model, not a property of your robot: check each one "
        "(the comments say what) before you trust a simulation, and before anything reaches "
        "hardware. Units: SI (m, kg, s, N, N m); angles in rad unless written with `deg`.",
        "Joints in chain order (base to tip): "
        + ", ".join(f"{i + 1} {k}" for i, k in enumerate(kinds))
        + ". Then: pdcodegen simulate THIS.yaml --controller linear (and nonlinear).",
    )
    text += _dump({"name": name, "description": description})
    text += "\n" + _comment(
        "The chain: urdf.file is relative to this spec's folder, or absolute when the URDF lies "
        "outside it. Gravity points down the base link's z axis (ROS, REP 103): check that your "
        "base frame has z up."
    )
    ends = _Flow(file=reference, base=chain_ends.base, tip=chain_ends.tip)
    text += _dump({"urdf": ends, "gravity": [0, 0, -9.81]})
    text += "\n" + _comment(
        "Drives, by the URDF's joint names. armature: the motor's reflected rotor inertia, kg m^2 "
        "(kg for a prismatic joint); a URDF has none, so 0 here, while a geared arm's is often "
        "larger than its wrist links' inertia: put yours. viscous (N m s/rad) and coulomb (N m) "
        "are the file's <dynamics damping friction>, often a simulator's tuning rather than your "
        "drive's.",
        *(
            f"Joint {j}: <dynamics> viscous {b:g}, coulomb {c:g} left out: its time constant "
            f"1/{rate:.3g} s is too stiff for the {RATE_HZ} Hz step."
            for j, b, c, rate in stiff
        ),
    )
    text += _dump({"joints": drives})
    text += "\n"
    if efforts is not None:
        text += _comment(
            "From the file's <limit effort> (" + ", ".join(force[k] for k in kinds) + "): the "
            "simulated plant gets the torque saturated at these, and simulate lists every excess. "
            "Check them against your drives' continuous (not peak) torque. The largest "
            "feed-forward M q''_d + C q'_d + G along the trajectory, per joint: "
            + listed(feedforward)
            + "."
            + (
                " WARNING: above 80 % of the limit on joint(s) "
                + ", ".join(str(j) for j in over)
                + ": lower the trajectory's amplitude there, or check the limits."
                if over
                else ""
            )
        )
        text += _dump({"torque_limits": [float(e) for e in efforts]})
    else:
        missing = [i + 1 for i, s in enumerate(segments) if s.effort is None]
        text += _comment(
            "No torque_limits: joint(s) " + ", ".join(str(j) for j in missing) + " of the file "
            "have no <limit effort>. Add torque_limits: [one per joint] with your drives' torques."
        )
    text += "\n" + _comment(
        "Gains, not from a source. Per joint from the inertia it sees with the other joints "
        f"held, I_i = M_ii, at its smallest along the trajectory ({SAMPLES} configurations of "
        "q_d(t), rigid bodies"
        + (" and armature" if robot.has_armature else "")
        + "): "
        + listed(sizing.inertia)
        + " (largest M_ii there: "
        + listed(sizing.largest)
        + f"), for critically damped error dynamics of omega = {sizing.omega:g} rad/s: "
        f"kp = omega^2 I_i, kv = 2 omega I_i, rounded to {GAIN_DIGITS} significant digits. "
        "Sized from the smallest inertia so the sampled loop stays stable where the arm is "
        "lightest (gains from the largest M_ii anywhere made the Kinova Gen3's 1 kHz loop "
        "diverge near its upright pose): along the motion "
        f"h |eig(M^-1 Kv)| <= {sizing.h_kv:.2g} and "
        f"h^2 |eig(M^-1 Kp)| <= {sizing.h2_kp:.2g} at h = 1/{RATE_HZ} s (the sampled loop's "
        f"spectral radius {sizing.radius:.6f} < 1). Heavier configurations track more slowly "
        f"(slowest decay rate {sizing.slowest:.3g} 1/s). With armature or a payload, scale kp "
        "and kv with the inertia. The nonlinear law's kp/(alpha + |e|) is kp/alpha at e = 0: "
        "with alpha = beta = 1 both laws start alike."
    )
    gains = {"kp": list(sizing.kp), "kv": list(sizing.kv)}
    text += _dump(
        {"controller": {LINEAR: gains, NONLINEAR: {**gains, "alpha": [1] * n, "beta": [1] * n}}}
    )
    text += "\n" + _comment(
        f"Desired trajectory: per joint a sinusoid of period {PERIOD} s about the middle of its "
        "<limit lower upper> range (0 without limits), its amplitude at most "
        f"{AMPLITUDE_FRACTION:g} of the half range and {AMPLITUDE_MAX['revolute']:g} rad "
        f"({AMPLITUDE_MAX['prismatic']:g} m), its speed at most {VELOCITY_FRACTION:g} of "
        "<limit velocity>. Check that it is a motion your robot may make: joint limits say "
        "nothing of collisions. Amplitudes ("
        + ", ".join(unit[k] for k in kinds)
        + "): "
        + ", ".join(_decimal(a, 3) for a in motion.amplitude)
        + "."
    )
    text += _dump({"trajectory": {"q_d": motion.expressions()}})
    text += "\n" + _comment(
        f"Simulation: {t_final} s ({DECAY:g} time constants of the slowest mode, at least one "
        f"period, at most {T_FINAL_MAX} s), the C path at {RATE_HZ} Hz with the torque held over "
        "each step as firmware does; q0 is q_d(0) plus a small error (a few hundredths of a rad, "
        "a few mm for prismatic joints)."
    )
    q0_written = [
        f"{_decimal(q, 4)} rad" if k == "revolute" and abs(q) > 2 * math.pi else q
        for k, q in zip(kinds, q0, strict=True)
    ]
    text += _dump({"simulation": {"t_final": t_final, "rate_hz": RATE_HZ, "q0": q0_written}})

    _check_round_trip(text, urdf_path, spec_path, robot)
    console = [
        f"init: {name}: {n} joints, omega = {sizing.omega:g} rad/s, t_final = {t_final} s"
        + ("" if efforts is not None else ", no torque limits (a joint has no <limit effort>)")
    ]
    console += [
        f"init: joint {j}: <dynamics> friction left out (too stiff for {RATE_HZ} Hz)"
        for j, *_ in stiff
    ]
    if over:
        console.append(
            "init: the feed-forward exceeds 80 % of the torque limit on joint(s) "
            + ", ".join(map(str, over))
        )
    notes.extend(console)
    return InitResult(text, tuple(notes))


def _check_round_trip(text: str, urdf_path: Path, spec_path, robot) -> None:
    """The written spec must read back as this robot: anything else is our bug."""
    where = Path(spec_path) if spec_path is not None else Path.cwd() / f"{urdf_path.stem}.yaml"
    try:
        back = parse_spec(text, str(where))
    except SpecError as exc:
        raise RuntimeError(f"init wrote a spec the reader refuses: {exc}") from None
    if back.ndof != robot.ndof:
        raise RuntimeError("init wrote a spec of another chain")


def check_target(path: str | Path) -> Path:
    """Refuse (exit 2) an `-o` target that exists, is not .yaml or lies in no folder."""
    target = Path(path)
    shown = visible(str(target))
    if target.suffix.lower() not in (".yaml", ".yml"):
        raise InitError(f"{shown}: -o needs a .yaml (or .yml) file name")
    if os.path.lexists(target):
        raise InitError(f"{shown}: exists; init never replaces a file (choose another name)")
    if not target.absolute().parent.is_dir():
        raise InitError(
            f"{shown}: the folder {visible(str(target.absolute().parent))} does not exist"
        )
    return target


def write_new(path: Path, text: str) -> None:
    """Create `path` with `text` under a temporary name, then hard-link it into place: an
    existing file is never replaced, and a killed run leaves no half-written spec."""
    folder = path.absolute().parent
    fd, temporary = tempfile.mkstemp(prefix=f".{path.name}.pdcodegen-", dir=folder)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(text.encode("utf-8"))
        os.chmod(temporary, 0o644)
        try:
            os.link(temporary, path)
        except FileExistsError:
            raise InitError(
                f"{visible(str(path))}: appeared while init ran; not replaced"
            ) from None
    finally:
        os.unlink(temporary)
