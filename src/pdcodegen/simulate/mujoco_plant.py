"""MuJoCo as the plant: the generated controller against a simulator that is not pdcodegen's.

The plant is MuJoCo's own model of the robot, compiled by the official `mujoco` package from
the same URDF or MJCF file the spec's chain was read from (`RobotSpec.description_file`), and
stepped by the model's own integrator (`mj_step`). The controller is the compiled generated C
(`pdcodegen_control` of the closed-loop driver: any law of the control stage, by its index in
the driver's law table, and `<name>_saturate`), sampled at the
spec's rate and held in between (zero-order hold), its torque applied as `qfrc_applied`: what
firmware on the real arm does.

Where the two models must agree for the comparison to mean something, MuJoCo is told what the
spec says: gravity, and each chain joint's armature, damping (viscous friction) and frictionloss
(Coulomb level; MuJoCo's is a constraint, pdcodegen's the smooth model of the spec). Contacts and
joint limits are off (pdcodegen's plant has neither; the meshes are not read) and the model's
actuators are switched off (the controller drives the joints). A joint that leaves the model's
range is reported. The model must hold exactly the chain's joints: a model with more (a gripper,
a floating base) is refused with the names.
"""

from __future__ import annotations

import ctypes
import math
from pathlib import Path

import numpy as np

from ..errors import PdcodegenError
from ..safe_text import visible

# MuJoCo's step is the spec's control period divided into substeps no longer than this: the
# model's first-order integrators then add an error far below the tracking errors reported
MAX_TIMESTEP = 1e-4


class MujocoPlantError(PdcodegenError):
    """The spec's robot has no MuJoCo model that matches its chain."""


def _urdf_for_mujoco(path: str, data: bytes) -> str:
    """The URDF with its geometry removed (meshes are not read) and MuJoCo's compiler told to
    keep every body (`fusestatic` off) and the inertias as written."""
    from lxml import etree

    from ..spec import urdf

    root = urdf._xml_root(path, urdf._checked_text(path, data))
    for link in root.findall("link"):
        for element in link.findall("visual") + link.findall("collision"):
            link.remove(element)
    for element in root.findall("mujoco"):
        root.remove(element)
    extension = etree.SubElement(root, "mujoco")
    etree.SubElement(
        extension, "compiler", discardvisual="true", fusestatic="false", balanceinertia="false"
    )
    return etree.tostring(root, encoding="unicode")


def mujoco_model(spec):
    """MuJoCo's model of the spec's robot, set up as the plant (see the module docstring), and
    the qpos/dof index of each chain joint in chain order."""
    from ..mujoco_import import import_mujoco

    mujoco = import_mujoco()

    from ..spec import mjcf

    file = spec.description_file
    if file is None:
        raise MujocoPlantError(
            f"{visible(spec.path)}: --plant mujoco needs the robot as a URDF or MJCF file "
            f"(this spec's chain is {spec.kinematics}); MuJoCo builds its plant from that file"
        )
    data = Path(file).read_bytes()
    if Path(file).suffix.lower() == ".xml":
        model, _ = mjcf.compile_model(file, data)
    else:
        try:
            model = mujoco.MjModel.from_xml_string(_urdf_for_mujoco(file, data))
        except ValueError as exc:
            message = visible(" ".join(str(exc).split()))[:200]
            raise MujocoPlantError(f"{visible(file)}: MuJoCo refused the URDF: {message}") from None
    joint = mujoco.mjtObj.mjOBJ_JOINT
    names = [link.segment.joint for link in spec.links]
    ids = [mujoco.mj_name2id(model, joint, name) for name in names]
    others = [
        mujoco.mj_id2name(model, joint, j) or f"#{j}" for j in range(model.njnt) if j not in ids
    ]
    if any(j < 0 for j in ids) or others:
        shown = ", ".join(visible(n) for n in others[:6]) or "none"
        raise MujocoPlantError(
            f"{visible(file)}: the MuJoCo model's joints are not exactly the chain's (others: "
            f"{shown}): --plant mujoco takes a model of the chain alone"
        )
    qpos = np.array([model.jnt_qposadr[j] for j in ids])
    dof = np.array([model.jnt_dofadr[j] for j in ids])
    model.opt.gravity[:] = [float(g) for g in spec.resolved.gravity]
    for i, link in enumerate(spec.resolved.links):
        model.dof_armature[dof[i]] = float(link.armature)
        model.dof_damping[dof[i]] = float(link.viscous)
        model.dof_frictionloss[dof[i]] = float(link.coulomb)
    model.opt.disableflags |= int(
        mujoco.mjtDisableBit.mjDSBL_CONTACT
        | mujoco.mjtDisableBit.mjDSBL_LIMIT
        | mujoco.mjtDisableBit.mjDSBL_ACTUATION
    )
    return model, qpos, dof, ids


def simulate_mujoco(code, spec, controller: str, gains, x0, steps: int, rate_hz: float, log,
                    saturate: bool = False):  # fmt: skip
    """The sampled closed loop on MuJoCo's plant, as a `closed_loop.Run` of the sampled C path."""
    from ..mujoco_import import import_mujoco

    mujoco = import_mujoco()

    from .closed_loop import Run, SimulationError, c_gain_arrays

    model, qpos, dof, ids = mujoco_model(spec)
    n = code.ndof
    period = 1.0 / rate_hz
    substeps = max(1, math.ceil(period / min(model.opt.timestep, MAX_TIMESTEP) - 1e-9))
    model.opt.timestep = period / substeps
    integrator = mujoco.mjtIntegrator(model.opt.integrator).name.removeprefix("mjINT_")
    log(
        f"simulate: mujoco  {steps} steps at {rate_hz:g} Hz, MuJoCo {mujoco.__version__} plant "
        f"({integrator.lower()}, {substeps} substeps of {model.opt.timestep:.3g} s), "
        "zero-order hold"
    )
    data = mujoco.MjData(model)
    data.qpos[qpos] = x0[:n]
    data.qvel[dof] = x0[n:]
    mujoco.mj_forward(model, data)
    dbl = ctypes.POINTER(ctypes.c_double)

    def ptr(array: np.ndarray):
        return array.ctypes.data_as(dbl)

    del controller  # the law is gains.law
    law = code.law_index(gains.law)
    pointers, _alive = c_gain_arrays(gains)
    rows = steps + 1
    t = np.arange(rows) * period
    q, dq, q_d, dq_d, tau, applied = (np.zeros((rows, n)) for _ in range(6))
    x = np.zeros(2 * n)
    ranges = [(model.jnt_range[j], bool(model.jnt_limited[j])) for j in ids]
    left = [None] * n
    for k in range(rows):
        x[:n], x[n:] = data.qpos[qpos], data.qvel[dof]
        q[k], dq[k] = x[:n], x[n:]
        code.library.pdcodegen_control(
            law, 1 if saturate else 0, float(t[k]), ptr(x), pointers, ptr(q_d[k]),
            ptr(dq_d[k]), ptr(tau[k]), ptr(applied[k]),
        )  # fmt: skip
        for i, ((low, high), limited) in enumerate(ranges):
            if limited and left[i] is None and not low <= x[i] <= high:
                left[i] = float(t[k])
        if k == steps:
            break
        data.qfrc_applied[:] = 0.0
        data.qfrc_applied[dof] = applied[k]
        for _ in range(substeps):
            mujoco.mj_step(model, data)
        if not np.all(np.isfinite(data.qpos)):
            raise SimulationError(f"the MuJoCo plant diverged after t = {t[k]:.4g} s")
    for i, when in enumerate(left):
        if when is not None:
            name = visible(spec.links[i].name)
            log(f"simulate: mujoco  joint {name} left the model's range at t = {when:.4g} s "
                "(limits are off in this plant, as in pdcodegen's)")  # fmt: skip
    run = Run("c", t, q, dq, q_d, dq_d, tau)  # the sampled C controller; the plant is MuJoCo
    run.tau_applied = applied
    return run
