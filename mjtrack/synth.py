"""Synthetic sequences with ground truth: a textured person in a textured scene, rendered.

The person wears a print of random blobs (a plain body has no interior gradients to track;
METHOD.md found a regular checker gives false matches) in front of a blob-textured wall, on a
textured floor. ``synthesise`` writes a sequence folder that ``mjtrack run`` reads.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
from pathlib import Path

import mujoco
import numpy as np

from .body import BodySize, body_xml, scene_xml
from .camera import Camera
from .errors import MjtrackError
from .io import write_image, write_npz, write_text
from .model import BodyModel
from .motions import (
    CAMERA_AZIMUTH,
    STAIR_RISE,
    STAIR_STEPS,
    STAIR_TREAD,
    Motion,
    gaussian_smooth,
    generate,
)
from .result import truth_arrays
from .settings import SETTINGS_FILE, format_settings

#: Colours of the blob prints (two per material), RGB in [0, 1].
PRINTS = {
    "skin": ((0.86, 0.67, 0.56), (0.62, 0.44, 0.36)),
    "shirt": ((0.16, 0.30, 0.62), (0.92, 0.90, 0.82)),
    "trousers": ((0.20, 0.20, 0.23), (0.72, 0.60, 0.42)),
    "shoe": ((0.12, 0.09, 0.07), (0.60, 0.55, 0.50)),
    "wall": ((0.74, 0.72, 0.66), (0.42, 0.46, 0.50)),
    "floor": ((0.55, 0.50, 0.44), (0.33, 0.31, 0.29)),
    "prop": ((0.55, 0.36, 0.22), (0.80, 0.70, 0.52)),
}


def blob_print(
    rng: np.random.Generator, height: int, width: int, colours, blob: float
) -> np.ndarray:
    """A tileable print of random blobs (H, W, 3) uint8.

    Parameters
    ----------
    blob : float
        Blob size, texels (the standard deviation of the smoothing).
    """
    noise = rng.standard_normal((height, width))
    fy = np.fft.fftfreq(height)[:, None]
    fx = np.fft.rfftfreq(width)[None, :]
    kernel = np.exp(-2 * (np.pi * blob) ** 2 * (fx**2 + fy**2))
    field = np.fft.irfft2(np.fft.rfft2(noise) * kernel, s=(height, width))
    field /= field.std() + 1e-12
    # Three tones: colour a, their mix, colour b, with soft edges.
    a, b = (np.asarray(c, float) for c in colours)
    tone = np.clip(0.5 + 0.9 * field, 0, 1)[..., None]
    tone = np.round(tone * 2) / 2 * 0.75 + tone * 0.25
    return np.clip(255 * (a + (b - a) * tone), 0, 255).astype(np.uint8)


def _props_xml(motion: Motion) -> tuple[str, str]:
    """Worldbody and asset fragments for the walls and the motion's props.

    The walls stand 3.5 m behind the farthest point of the path and 6 m behind its start, so
    the person never walks into them.
    """
    x0 = float(motion.root[:, 0].min()) - 6.0
    y1 = float(motion.root[:, 1].max()) + 3.5
    world = [
        f'    <geom name="wall" type="plane" size="60 4 0.1" pos="0 {y1:.3f} 3.5" zaxis="0 -1 0"'
        ' material="wall" group="2"/>',
        f'    <geom name="wall_side" type="plane" size="60 4 0.1" pos="{x0:.3f} 0 3.5" zaxis="1 0 0"'
        ' material="wall" group="2"/>',
    ]
    asset = [
        '    <texture name="wall" type="2d" builtin="flat" width="512" height="512" rgb1="1 1 1"/>',
        '    <material name="wall" texture="wall" texrepeat="3 3" texuniform="true"/>',
        '    <texture name="prop" type="2d" builtin="flat" width="256" height="256" rgb1="1 1 1"/>',
        '    <material name="prop" texture="prop" texrepeat="2 2" texuniform="true"/>',
    ]
    if "stairs" in motion.props:
        edge, top = motion.props["stairs"]
        # A landing, then the treads descending along +x.
        world.append(
            f'    <geom name="landing" type="box" size="2 1.2 {top / 2:.4f}" '
            f'pos="{edge - 2:.4f} 0 {top / 2:.4f}" material="prop" group="2"/>'
        )
        for i in range(1, STAIR_STEPS + 1):
            h = top - STAIR_RISE * i
            if h <= 0:
                break
            x = edge + STAIR_TREAD * (i - 0.5)
            world.append(
                f'    <geom name="step{i}" type="box" size="{STAIR_TREAD / 2:.4f} 1.2 {h / 2:.4f}" '
                f'pos="{x:.4f} 0 {h / 2:.4f}" material="prop" group="2"/>'
            )
    if "chair" in motion.props:
        x, seat = motion.props["chair"]
        world += [
            f'    <geom name="seat" type="box" size="0.22 0.24 0.025" pos="{x:.4f} 0 {seat - 0.025:.4f}" material="prop" group="2"/>',
            f'    <geom name="back" type="box" size="0.025 0.24 0.25" pos="{x - 0.24:.4f} 0 {seat + 0.25:.4f}" material="prop" group="2"/>',
        ]
        for dx in (-0.2, 0.2):
            for dy in (-0.22, 0.22):
                world.append(
                    f'    <geom type="box" size="0.02 0.02 {seat / 2 - 0.025:.4f}" '
                    f'pos="{x + dx:.4f} {dy} {seat / 2 - 0.025:.4f}" material="prop" group="2"/>'
                )
    return "\n".join(world) + "\n", "\n".join(asset) + "\n"


def scene_model(
    size: BodySize, motion: Motion, seed: int, *, clutter: bool = False
) -> mujoco.MjModel:
    """The rendering scene: body, floor, wall, props; every texture a blob print."""
    world, asset = _props_xml(motion)
    if clutter:
        world += (
            '    <body name="clutter" mocap="true" pos="0 1.2 0.9">\n'
            '      <geom type="box" size="0.35 0.05 0.6" material="prop" group="2"/>\n'
            "    </body>\n"
        )
    xml = scene_xml("human.xml", extra_worldbody=world, extra_asset=asset)
    m = mujoco.MjModel.from_xml_string(xml, assets={"human.xml": body_xml(size).encode()})
    rng = np.random.default_rng(seed)
    for i in range(m.ntex):
        name = m.texture(i).name
        w, h = int(m.tex_width[i]), int(m.tex_height[i])
        colours = PRINTS.get(name, PRINTS["prop"])
        blob = {"wall": 6.0, "floor": 5.0}.get(name, 8.0)
        img = blob_print(rng, h, w, colours, blob)
        if m.tex_nchannel[i] != 3:
            raise MjtrackError(f"texture {name} has {m.tex_nchannel[i]} channels, expected 3")
        m.tex_data[m.tex_adr[i] : m.tex_adr[i] + w * h * 3] = img.ravel()
    return m


def camera_path(
    motion: Motion,
    model: BodyModel,
    *,
    width: int,
    height: int,
    fovy: float,
    distance: float,
    azimuth: float,
    elevation: float,
) -> list[Camera]:
    """Per-frame cameras: a tracking shot along the smoothed root path, or a fixed camera.

    The camera looks at the person from their right side, turned ``azimuth`` degrees toward
    their front and raised ``elevation`` degrees, from ``distance`` m.
    """
    adr = [model.model.jnt_qposadr[model.joint_id(n)] for n in ("root_x", "root_y", "root_z")]
    root = motion.qpos[:, adr]
    T = len(root)
    if motion.camera == "fixed" or T == 1:
        centre = np.tile(root.mean(axis=0), (T, 1))
    else:
        centre = np.stack([gaussian_smooth(root[:, i], 20.0) for i in range(3)], axis=1)
    centre[:, 2] = centre[:, 2] + 0.10  # look a little above the pelvis
    az, el = math.radians(azimuth), math.radians(elevation)
    offset = distance * np.array(
        [math.sin(az) * math.cos(el), -math.cos(az) * math.cos(el), math.sin(el)]
    )
    return [Camera.look_at(c + offset, c, width=width, height=height, fovy=fovy) for c in centre]


def synthesise(
    out: str | Path,
    *,
    motion: str = "walk",
    width: int = 320,
    height: int = 240,
    fps: float = 30.0,
    frames: int = 90,
    noise: float = 0.0,
    seed: int = 0,
    size: BodySize | None = None,
    fovy: float = 45.0,
    distance: float = 3.0,
    azimuth: float | None = None,
    elevation: float = 8.0,
    profile: str | None = None,
    vanish: int | None = None,
    mocap: str | Path | None = None,
    skeleton: str | Path | None = None,
    render_scale: float = 1.0,
    clutter: bool = False,
    camera: str | None = None,
    progress=None,
) -> Path:
    """Render a synthetic sequence folder with its settings, camera track and ground truth.

    Parameters
    ----------
    out : path
        The folder to write (created; must be empty if it exists).
    motion : str
        One of :data:`mjtrack.motions.MOTIONS`.
    width, height : int
        Image size, pixels.
    fps : float
    frames : int
    noise : float
        Standard deviation of Gaussian pixel noise, grey levels.
    seed : int
        Seeds the prints and the noise.
    size : BodySize, optional
        The person's body (the average 1.70 m adult by default).
    fovy, distance, azimuth, elevation : float
        Camera: vertical field of view (degrees), distance (m), azimuth and elevation (degrees).
        The azimuth is turned from the person's right side toward their front; by default the
        motion's (:data:`mjtrack.motions.CAMERA_AZIMUTH`).
    profile : str, optional
        The parameter profile the settings name (the motion's paper profile by default).
    vanish : int, optional
        From this frame on the person is gone and the frames show the scene alone (to test
        that tracking reports itself lost); the truth keeps the motion.
    mocap, skeleton : path, optional
        A motion capture clip (.bvh, or .amc with its .asf skeleton) retargeted onto the body
        (see :mod:`mjtrack.retarget`) instead of a procedural motion; ``frames`` then caps its
        length (0 for the whole clip).
    render_scale : float
        Render (and keep as truth) a body whose limbs are this many times longer than the
        body the settings give the tracker: a body-size mismatch.
    clutter : bool
        Add a textured box that moves to and fro behind the person.
    camera : {"follow", "fixed"}, optional
        A tracking shot or a fixed camera (by default the motion's: fixed for the chair).
    progress : callable, optional
        Called with the number of frames written so far.
    """
    out = Path(out)
    if not (8 <= width <= 4096 and 8 <= height <= 4096):
        raise MjtrackError(f"size: {width}x{height} is not between 8x8 and 4096x4096")
    if not fps > 0:
        raise MjtrackError(f"--fps {fps:g}: must be positive")
    if not noise >= 0:
        raise MjtrackError(f"--noise {noise:g}: must be 0 or more (grey levels)")
    if not 0.5 <= render_scale <= 2.0:
        raise MjtrackError(f"--render-scale {render_scale} is not in [0.5, 2]")
    if out.exists() and any(out.iterdir()):
        raise MjtrackError(f"{out}: the folder exists and is not empty")
    size = size or BodySize.from_height()
    render_size = size.scaled(render_scale) if render_scale != 1.0 else size
    model = BodyModel.from_size(render_size)
    if mocap is not None:
        mot = mocap_motion(model, mocap, skeleton, fps=fps, frames=frames)
        motion = mot.name
        frames = len(mot.qpos)
    else:
        if frames < 2:
            raise MjtrackError(f"frames: need at least 2, got {frames}")
        mot = generate(model, motion, frames=frames, fps=fps)
    if camera is not None:
        if camera not in ("follow", "fixed"):
            raise MjtrackError(f"--camera must be follow or fixed, not {camera!r}")
        mot = dataclasses.replace(mot, camera=camera)
    if azimuth is None:
        azimuth = CAMERA_AZIMUTH.get(motion, 25.0)
    cams = camera_path(
        mot,
        model,
        width=width,
        height=height,
        fovy=fovy,
        distance=distance,
        azimuth=azimuth,
        elevation=elevation,
    )
    scene = scene_model(render_size, mot, seed, clutter=clutter)
    data = mujoco.MjData(scene)
    (out / "frames").mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed + 1)
    from .render import SceneRenderer

    with SceneRenderer(scene, width, height, shadows=False) as renderer:
        for i, (q, cam) in enumerate(zip(mot.qpos, cams, strict=True)):
            data.qpos[:] = q
            if vanish is not None and i >= vanish:
                data.qpos[model.model.jnt_qposadr[model.joint_id("root_z")]] = -50.0
            if clutter:
                data.mocap_pos[0] = _clutter_position(mot, i, fps)
            mujoco.mj_kinematics(scene, data)
            img = renderer.render(data, cam)
            if noise > 0:
                img = (
                    np.clip(img + rng.normal(0, noise, img.shape), 0, 255).round().astype(np.uint8)
                )
            write_image(out / "frames" / f"{i:06d}.png", img)
            if progress is not None:
                progress(i + 1)
    _write_camera_track(out / "camera_track.csv", cams)
    start_pose = {k: round(v, 6) for k, v in model.named(mot.qpos[0], degrees=True).items()}
    settings = {
        "sequence": {"frames": "frames", "fps": float(fps)},
        "camera": {
            "width": width,
            "height": height,
            "fovy": float(fovy),
            "position": [round(float(x), 6) for x in cams[0].position],
            "look_at": [round(float(x), 6) for x in cams[0].position + cams[0].rotation[2]],
            "up": [0.0, 0.0, 1.0],
            "track": "camera_track.csv",
        },
        "body": {"model": "bundled", "height": round(size.height, 6)},
        "track": {
            "params": profile or mot.profile,
            "start": 0,
            "direction": "forward",
            "mirror": mot.mirror,
        },
        "pose": start_pose,
    }
    if size != BodySize.from_height(size.height):
        default = BodySize.from_height(size.height)
        settings["body"]["size"] = {
            k: round(getattr(size, k), 6)
            for k in BodySize.fields()
            if k != "height" and getattr(size, k) != getattr(default, k)
        }
    made = (
        f"seed {seed}, noise {noise}"
        + (f", limbs x{render_scale} of the tracked body" if render_scale != 1 else "")
        + (", clutter" if clutter else "")
    )
    comments = {
        "sequence": f"Synthetic '{motion}' sequence written by mjtrack synth ({made}).",
        "pose": "The model's pose in the start frame (degrees for hinges, m for slides).",
    }
    write_text(out / SETTINGS_FILE, format_settings(settings, comments))
    write_npz(out / "truth.npz", truth_arrays(model, mot.qpos, np.arange(frames), fps, motion))
    return out


def mocap_motion(model: BodyModel, path, skeleton, *, fps: float, frames: int = 0) -> Motion:
    """A captured clip retargeted onto ``model`` as a Motion (at most ``frames`` frames)."""
    from .mocap import read_clip
    from .retarget import retarget

    clip = read_clip(path, skeleton)
    r = retarget(model, clip, fps=fps)
    qpos = r.qpos[:frames] if frames else r.qpos
    if len(qpos) < 2:
        raise MjtrackError(f"{path}: fewer than 2 frames at {fps:g} fps")
    adr = [model.model.jnt_qposadr[model.joint_id(n)] for n in ("root_x", "root_y", "root_z")]
    root = qpos[:, adr].copy()
    travels = np.linalg.norm(root[-1, :2] - root[0, :2]) > 1.0
    return Motion(Path(path).stem, qpos, "follow" if travels else "fixed", {}, "full", "auto", root)


def _clutter_position(motion: Motion, i: int, fps: float) -> np.ndarray:
    """The clutter box: 1.2 m behind the person, swinging 1.2 m to either side every 4 s."""
    centre = motion.root.mean(axis=0) if motion.camera == "fixed" else motion.root[i]
    return np.array([centre[0] + 1.2 * np.sin(2 * np.pi * i / (4.0 * fps)), centre[1] + 1.2, 0.9])


def _write_camera_track(path: Path, cams: list[Camera]) -> None:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["frame", "x", "y", "z", "look_x", "look_y", "look_z"])
    for i, c in enumerate(cams):
        look = c.position + c.rotation[2]
        w.writerow([i] + [f"{v:.6f}" for v in (*c.position, *look)])
    write_text(path, buf.getvalue())
