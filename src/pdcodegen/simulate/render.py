"""The motion seen: an animation and a filmstrip of the arm tracking its desired motion.

Every frame draws the arm at the simulated q (opaque) and a translucent ghost at q_d, both as
capsules between successive joint frames of the chain, a sphere at each body's centre of mass
and a stub from the last joint to the last body's centre of mass, so any spec renders the same
way (planar, DH, URDF or MJCF; no meshes are read). The forward kinematics is the chain's own,
numerically; MuJoCo only rasterises the geoms (`mujoco.Renderer`, offscreen through EGL or
OSMesa: `mujoco_import`). The camera is fixed for a whole run, aimed at the box that every frame
of both arms fills. Output: `animation.gif` (imageio) and `filmstrip.png`, deterministic for
the same run and renderer.
"""

from __future__ import annotations

import io

import numpy as np

from ..model.chain import Chain

WIDTH, HEIGHT = 320, 240
FRAMES = 48  # over the whole run, at most
STRIP = 6  # frames side by side in the filmstrip
ARM_RGBA = np.array([0.20, 0.35, 0.80, 1.0], dtype=np.float32)
GHOST_RGBA = np.array([0.95, 0.45, 0.10, 0.35], dtype=np.float32)


class RenderUnavailable(Exception):
    """No offscreen renderer could start here; the message says why."""


def _numeric_chain(chain: Chain):
    joints = []
    for joint in chain.joints:
        rotation = np.array([[chain.value(x) for x in row] for row in joint.rotation.tolist()])
        translation = np.array([chain.value(x) for x in joint.translation])
        axis = np.array([chain.value(x) for x in joint.axis])
        joints.append((rotation, translation, axis / np.linalg.norm(axis), joint.revolute))
    coms = [np.array([chain.value(x) for x in body.com]) for body in chain.bodies]
    return joints, coms


def _rotation_about(axis: np.ndarray, angle: float) -> np.ndarray:
    x, y, z = axis
    c, s = np.cos(angle), np.sin(angle)
    k = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    return np.eye(3) + s * k + (1 - c) * (k @ k)


def frame_points(joints, coms, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The base and each joint frame's origin (n + 1 points), and each body's COM, at q."""
    rotation, origin = np.eye(3), np.zeros(3)
    points, centres = [origin.copy()], []
    for (placement, translation, axis, revolute), com, value in zip(joints, coms, q, strict=True):
        origin = origin + rotation @ translation
        rotation = rotation @ placement
        if revolute:
            rotation = rotation @ _rotation_about(axis, value)
        else:
            origin = origin + rotation @ (axis * value)
        points.append(origin.copy())
        centres.append(origin + rotation @ com)
    return np.array(points), np.array(centres)


def _add_geom(mujoco, scene, kind, size, position, rgba, to=None) -> None:
    if scene.ngeom >= scene.maxgeom:
        return
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(geom, kind, np.array(size, float), position, np.eye(3).ravel(), rgba)
    if to is not None:
        mujoco.mjv_connector(geom, kind, size[0], position, to)
    scene.ngeom += 1


def _draw_arm(mujoco, scene, points, centres, radius, rgba) -> None:
    capsule, sphere = mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_SPHERE
    for a, b in zip(points[:-1], points[1:], strict=True):
        if np.linalg.norm(b - a) > 1e-9:
            _add_geom(mujoco, scene, capsule, (radius, 0, 0), a, rgba, to=b)
        _add_geom(mujoco, scene, sphere, (1.4 * radius, 0, 0), a, rgba)
    if np.linalg.norm(centres[-1] - points[-1]) > 1e-9:  # the last body has no next joint
        _add_geom(mujoco, scene, capsule, (radius, 0, 0), points[-1], rgba, to=centres[-1])
    for centre in centres:
        _add_geom(mujoco, scene, sphere, (0.8 * radius, 0, 0), centre, rgba)


# a white-to-blue-grey background (a built-in texture: no file is read) and one light
_STAGE = (
    '<mujoco><visual><global offwidth="640" offheight="480"/></visual><asset>'
    '<texture type="skybox" builtin="gradient" rgb1="1 1 1" rgb2="0.78 0.82 0.88" width="64" '
    'height="64"/></asset><worldbody><light pos="0 0 10" dir="0 0 -1" directional="true"/>'
    "</worldbody></mujoco>"
)


def _view(points: np.ndarray) -> tuple[float, float]:
    """Camera azimuth and elevation (degrees): square onto the plane of a planar motion (the
    points' direction of least spread), else a three-quarter view from above."""
    centred = points - points.mean(axis=0)
    values, vectors = np.linalg.eigh(centred.T @ centred)
    if values[0] > 0.05 * values[-1]:
        return 135.0, -25.0
    forward = vectors[:, 0] if vectors[2, 0] <= 0 else -vectors[:, 0]  # looking down or level
    elevation = float(np.degrees(np.arcsin(np.clip(forward[2], -1, 1))))
    if elevation < -89:  # straight down: the azimuth only turns the picture
        return 90.0, -89.0
    return float(np.degrees(np.arctan2(forward[1], forward[0]))), elevation


def render_frames(chain: Chain, t, q, q_d, frames: int = FRAMES) -> list[np.ndarray]:
    """RGB images (HEIGHT, WIDTH, 3) of the arm at q and its ghost at q_d, evenly over the run."""
    from ..mujoco_import import import_mujoco, offscreen_backend

    if offscreen_backend() is None:
        raise RenderUnavailable("no offscreen OpenGL (EGL or OSMesa) is installed")
    mujoco = import_mujoco()
    joints, coms = _numeric_chain(chain)
    picks = np.unique(np.linspace(0, len(t) - 1, min(frames, len(t))).round().astype(int))
    shapes = [frame_points(joints, coms, q[k]) for k in picks]
    ghosts = [frame_points(joints, coms, q_d[k]) for k in picks]
    everything = np.vstack([np.vstack(s) for s in shapes + ghosts])
    low, high = everything.min(axis=0), everything.max(axis=0)
    extent = float(np.max(high - low)) or 1.0
    radius = 0.025 * extent
    model = mujoco.MjModel.from_xml_string(_STAGE)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    camera = mujoco.MjvCamera()
    camera.lookat[:] = (low + high) / 2
    camera.distance = 1.7 * extent
    camera.azimuth, camera.elevation = _view(everything)
    try:
        renderer = mujoco.Renderer(model, HEIGHT, WIDTH)
    except Exception as exc:  # noqa: BLE001 - any failure to start GL is the machine's
        raise RenderUnavailable(f"the offscreen renderer did not start ({exc})") from None
    images = []
    try:
        for (points, centres), (ghost_points, ghost_centres) in zip(shapes, ghosts, strict=True):
            renderer.update_scene(data, camera)
            scene = renderer.scene
            _draw_arm(mujoco, scene, ghost_points, ghost_centres, radius * 1.15, GHOST_RGBA)
            _draw_arm(mujoco, scene, points, centres, radius, ARM_RGBA)
            images.append(renderer.render().copy())
    finally:
        renderer.close()
    return images


def animation_gif(images: list[np.ndarray], seconds: float) -> bytes:
    import imageio.v3 as iio

    duration_ms = max(20, int(round(1000 * seconds / max(len(images), 1))))
    buffer = io.BytesIO()
    iio.imwrite(buffer, np.stack(images), extension=".gif", duration=duration_ms, loop=0)
    return buffer.getvalue()


def filmstrip_png(images: list[np.ndarray], count: int = STRIP) -> bytes:
    import imageio.v3 as iio

    picks = np.unique(np.linspace(0, len(images) - 1, min(count, len(images))).round().astype(int))
    strip = np.hstack([images[k] for k in picks])
    buffer = io.BytesIO()
    iio.imwrite(buffer, strip, extension=".png")
    return buffer.getvalue()


def motion_figures(chain: Chain, run) -> dict[str, bytes]:
    """{"animation.gif": ..., "filmstrip.png": ...} of one simulated run (`closed_loop.Run`)."""
    images = render_frames(chain, run.t, run.q, run.q_d)
    return {
        "animation.gif": animation_gif(images, float(run.t[-1] - run.t[0])),
        "filmstrip.png": filmstrip_png(images),
    }
