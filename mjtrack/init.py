"""``mjtrack init``: write a sequence's settings from its frames alone (fixed camera).

The person's pixels come from MediaPipe's person segmentation where it is installed
(:mod:`mjtrack.person`), else from a median background model. A level camera is assumed, with the
field of view given (50 degrees by default): it is not estimated, because for a level camera
and one person it cancels against the unknown distance in every cue (height in pixels, row of
the feet, speed in the image); the fit's IoU over 35 to 65 degrees is flat within its own
noise on the shared clips. The person's height in pixels gives their distance (for a body of
the given height), the row of their feet the camera's height, and the drift of their pixels over
the sequence the way they walk. The start pose is then fitted so that the rendered silhouette
covers the person's (coordinate search on the intersection over union, proximal joints first).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from . import person
from .background import Background, iou
from .body import BodySize
from .camera import Camera
from .errors import MjtrackError
from .frames import IMAGE_SUFFIXES, VIDEO_SUFFIXES, FrameSource
from .maps import RaycastMaps
from .model import BodyModel
from .settings import SETTINGS_FILE, format_settings

#: Passes of the silhouette refinement that init writes for real video (TrackOptions.refine):
#: on the shared clips it lifts the mean IoU 0.73 -> 0.78 (walk) and 0.67 -> 0.70 (run), and
#: no frame under 0.6 remains; it costs about a third of the speed.
REFINE = 2
#: Weight of the heading prior that init writes for real video (TrackOptions.heading): the
#: shared walk's model faced 45 to 60 degrees too far toward the camera without it (the
#: person faces left throughout), 8 to 12 with it, for a mean IoU about 0.01 lower.
HEADING = 4.0
#: The trunk-anchor squeeze that init writes for real video (TrackOptions.anchor_squeeze): 0,
#: all anchors kept. The image barely fixes a real person's yaw, and the start frame's trunk
#: anchors hold it; dropping them as the estimate turned let the model spin round where the
#: shared walk's person stops (1 of 3 row-sampling seeds turned 180 degrees).
ANCHOR_SQUEEZE = 0.0
#: The search for legs off the person that init writes for real video
#: (TrackOptions.find_limbs): off. A real person's print shows less steadily than a synthetic
#: one, so the search runs often and in vain (the shared walk: 40 searches, 2 taken, IoU
#: 0.813 -> 0.812, 20% slower), and the silhouette rows tie the legs to the person there.
FIND_LIMBS = False
#: The limb-length fit over the first frames that init writes for real video (``[track]
#: fit_limbs``, see :mod:`mjtrack.limbs`): off, since init has fitted the legs' lengths to
#: the person's silhouette.
FIT_LIMBS = 0
#: How init's settings keep the joints in their ranges (TrackOptions.ranges): each step solved
#: within them. The shared walk: mean IoU 0.814 -> 0.820 (min 0.692 -> 0.724), degraded
#: frames 43 -> 7, since a shoulder or elbow held at its limit no longer leaves the rest
#: fitted to a pose it cannot take; the run: 0.754 either way.
RANGES = "bound"
#: The expected deviation from the prediction that init writes for real video
#: (TrackOptions.sigma_rot, rad per frame): the steadier prediction of the paper's scale.
#: A real frame's brightness is noisier than a synthetic one's: the shared walk's mean IoU
#: is 0.817 at 0.05 and 0.808 at the default 0.1 (0.801 and min 0.650 with the ankles held
#: as they were before); the run's 0.771 at 0.05.
SIGMA_ROT = 0.05
#: The coarser scales' tolerance that init writes for real video (TrackOptions.coarse_tolerance):
#: the finest scale's, as before that option. The default 0.005 left the shared walk at 0.817
#: (min 0.708 rather than 0.685) but the run at 0.758 (min 0.678) rather than 0.771 (0.711);
#: a real clip's frames take their time in the silhouette refinement, not in the iterations.
COARSE_TOLERANCE = 0.001
#: The root pitch's pose-prior sigma that init writes for real video (TrackOptions.pitch_sigma,
#: rad): the silhouette rows hold the trunk, and the shared walk, held at the default, bent
#: at the pelvis in its turn (min IoU 0.707 -> 0.587, frame 101).
PITCH_SIGMA = 0.3

#: Weight of the keypoint rows that init writes where MediaPipe's keypoints are used
#: (TrackOptions.keypoints). At the default 0.3 the shared run's near arm, overlapped by the
#: far arm's mirror image, straightened 50 pixels away from its confident wrist keypoint.
#: Mean (min) IoU over three runs each (contour 0.29, 0.3, 0.31: the result of one run shifts
#: by 0.01 or so with any small change): the run 0.738 (0.640) at 0.3, 0.755 (0.667) at 1,
#: 0.761 (0.687) at 3, its near wrist 31 -> 6 pixels from its keypoint (median); the walk
#: 0.816 (0.693), 0.815 (0.713) and 0.817 (0.713).
KEYPOINTS = 3.0

#: The person's height in pixels that init has the frames tracked at (``[track] work_size``):
#: the silhouette is only as exact as its pixels. On the shared 720p walk (the person 400 px
#: tall) tracking at 640 wide (200 px) gives mean IoU 0.777, at 960 0.785, at full size 0.811,
#: at 6.8, 4.5 and 2.9 frames per second.
PERSON_PX = 400


def work_size(width: int, height: int, person_px: float) -> int:
    """``[track] work_size`` (the longer side as tracked, 0 for full size) at which a person
    ``person_px`` pixels tall in the (width, height) frames is ``PERSON_PX`` tall, if the
    frames are large enough (within a tenth of their size, they are tracked as they are)."""
    scale = PERSON_PX / max(person_px, 1.0)
    return 0 if scale >= 0.9 else max(64, round(max(width, height) * scale))


#: With a detector's keypoints, the fit's score loses this much per pixel of the sites' mean
#: distance from them (weighted by confidence), beside 0.02 per pixel of the chamfer distance.
#: The silhouette alone leaves an arm in front of the trunk where it starts (hanging): on the
#: shared run, 0, 0.01 and 0.03 give a start fit of IoU 0.749, 0.761 and 0.794 and a tracked
#: wrist 24, 26 and 7 pixels (median) from its keypoint, for a tracked IoU of 0.761, 0.753
#: and 0.754 (the walk: 0.800 with 0, 0.814 with 0.03).
FIT_KEYPOINTS = 0.03
#: Joints searched in the fit, in order (the trunk and thighs first), with their steps (deg).
FIT_JOINTS = (("root_pitch", 4.0), ("waist_flex", 4.0), ("left_hip_flex", 6.0),
              ("right_hip_flex", 6.0), ("left_knee", 8.0), ("right_knee", 8.0),
              ("left_shoulder_flex", 8.0), ("right_shoulder_flex", 8.0), ("left_elbow", 10.0),
              ("right_elbow", 10.0))  # fmt: skip


def find_frames(folder: Path) -> str:
    """The frames entry for a folder holding a video or a frames/ folder."""
    if (folder / "frames").is_dir():
        return "frames"
    videos = sorted(p.name for p in folder.iterdir() if p.suffix.lower() in VIDEO_SUFFIXES)
    if len(videos) == 1:
        return videos[0]
    if len(videos) > 1:
        raise MjtrackError(f"{folder}: several videos ({', '.join(videos)}); keep the one "
                           "to track in the folder")  # fmt: skip
    images = [p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES]
    if images:
        return "."
    raise MjtrackError(f"{folder}: no video and no frames/ folder to set up")


def initialise(folder: str | Path, *, frame: int | None = None, fovy: float = 50.0,
               height: float = 1.70, fps: float | None = None,
               foreground: str = "auto", keypoints: str = "auto") -> dict:  # fmt: skip
    """Fit the model to ``frame`` (the frame where the person shows most, by default).

    ``foreground`` is how the person's pixels are told (``[sequence] foreground``):
    ``"person"`` (MediaPipe's segmentation), ``"background"`` (a median background), or
    ``"auto"``: the person segmentation where MediaPipe is installed. ``keypoints`` is
    whether MediaPipe's 2-D keypoints are used (``[sequence] keypoints``: ``"mediapipe"`` or
    ``"none"``; ``"auto"``: where it is installed); they also tell which way the person
    faces in the start frame.

    Returns a dict with the settings written, the fit's IoU, and the overlay image.
    """
    from .overlay import draw_outline

    folder = Path(folder)
    if not folder.is_dir():
        raise MjtrackError(f"{folder}: no such folder")
    frames_entry = find_frames(folder)
    source = FrameSource(folder / frames_entry)
    first = source.read(source.indices[0])
    H, W = first.shape[:2]
    if foreground not in ("auto", "person", "background"):
        raise MjtrackError(f"--foreground {foreground}: expected one of auto, person, background")
    if keypoints not in ("auto", "mediapipe", "none"):
        raise MjtrackError(f"--keypoints {keypoints}: expected one of auto, mediapipe, none")
    if "auto" in (foreground, keypoints):
        have = person.available()
        foreground = ("person" if have else "background") if foreground == "auto" else foreground
        keypoints = ("mediapipe" if have else "none") if keypoints == "auto" else keypoints
    detector = None
    if foreground == "person" or keypoints == "mediapipe":
        detector = person.PersonMasks.beside(source, folder)
    if foreground == "person":
        segmenter = detector
    else:
        bg = Background.from_frames(source.read, source.indices)

        def segmenter(i):
            return bg.mask(source.read(i))

    masks = {}
    step = max(1, len(source.indices) // 40)
    for i in source.indices[::step]:
        masks[i] = segmenter(i)
    if frame is None:  # the tallest view of the person that the image holds whole
        whole = {i: m for i, m in masks.items() if not (m[:, :3].any() or m[:, -3:].any())}
        frame = max(whole or masks, key=lambda i: _height_px(masks[i]))
    elif frame not in source.indices:
        raise MjtrackError(f"--frame {frame}: not a frame of {folder / frames_entry}")
    mask = masks.get(frame)
    if mask is None:
        mask = segmenter(frame)
    if mask.sum() < 100:
        why = ("the person segmenter finds nobody there; --foreground background tries a "
               "median background" if foreground == "person"
               else "the background model shows nothing moving there")  # fmt: skip
        raise MjtrackError(f"{folder}: no person found in frame {frame} ({why})")
    rows, cols = np.nonzero(mask)
    top, bottom = rows.min(), rows.max()
    cx, cy = (W - 1) / 2, (H - 1) / 2
    focal = 0.5 * H / math.tan(math.radians(fovy) / 2)
    size = BodySize.from_height(height)
    # Distance from the standing height in pixels (the chosen frame is the tallest).
    distance = focal * height / max(bottom - top, 1)
    cam_height = (bottom - cy) * distance / focal  # the feet are on the floor at z = 0
    camera = Camera.look_at([0.0, -distance, cam_height], [0.0, 0.0, cam_height], width=W,
                            height=H, focal=focal)  # fmt: skip
    # Where the person stands: the centre column of the mask, on the floor.
    u = float(np.median(cols))
    x = (u - cx) * distance / focal
    yaw = None
    if detector is not None:
        yaw = _facing(detector, source.indices, frame)
    if yaw is None:
        yaw = _walking_direction(masks)
    model = BodyModel.from_size(size)
    names = {"root_x": x, "root_y": 0.0, "root_z": size.hip_height, "root_yaw": math.degrees(yaw)}
    q = model.qpos_from_named(names, degrees=True)
    points = None
    if keypoints == "mediapipe":
        points = detector.keypoints(frame, model.site_names)
    q, score = _fit(model, q, camera, mask, points)
    dims, model, q = _fit_size(height, q, camera, mask, points)
    q, score = _fit(model, q, camera, mask, points)
    settings = {
        "sequence": {"frames": frames_entry, "fps": float(fps or getattr(source, "fps", None) or 30.0),
                     "foreground": foreground, "keypoints": keypoints},
        "camera": {"width": W, "height": H, "fovy": float(fovy),
                   "position": [0.0, round(-distance, 4), round(cam_height, 4)],
                   "look_at": [0.0, 0.0, round(cam_height, 4)], "up": [0.0, 0.0, 1.0]},
        "body": {"model": "bundled", "height": float(height), "size": dims},
        "track": {"params": "full", "start": int(frame), "direction": "both", "silhouette": 1.0,
                  "refine": REFINE, "heading": HEADING, "anchor_squeeze": ANCHOR_SQUEEZE,
                  "find_limbs": FIND_LIMBS, "fit_limbs": FIT_LIMBS, "ranges": RANGES,
                  "sigma_rot": SIGMA_ROT, "coarse_tolerance": COARSE_TOLERANCE,
                  "pitch_sigma": PITCH_SIGMA,
                  **({"keypoints": KEYPOINTS} if keypoints == "mediapipe" else {}),
                  "work_size": work_size(W, H, bottom - top)},
        "pose": {k: round(v, 3) for k, v in model.named(q, degrees=True).items()},
    }  # fmt: skip
    comments = {
        "sequence": f"Written by mjtrack init (silhouette fit IoU {score:.3f} in frame {frame})."
    }
    text = format_settings(settings, comments)
    from .io import write_image, write_text

    write_text(folder / SETTINGS_FILE, text)
    overlay = draw_outline(source.read(frame), model, q, camera)
    write_image(folder / f"init_{frame:06d}.png", overlay)
    return {"settings": settings, "iou": score, "frame": frame}


def _height_px(mask: np.ndarray) -> int:
    rows = np.flatnonzero(mask.any(axis=1))
    return int(rows.max() - rows.min()) if len(rows) else 0


def _facing(segmenter, indices, frame: int) -> float | None:
    """Yaw (rad) from the detector's feet around ``frame`` (0 where the toes point to the
    right of the image, pi to the left); None where it sees no foot well.

    The way a person faces, not the way they move: the shared walk's person walks back
    to the right, backwards, still facing left.
    """
    feet = ("left_heel", "left_toe", "right_heel", "right_toe")
    i = list(indices).index(frame)
    votes = []
    for f in list(indices)[max(0, i - 5) : i + 6]:
        p = segmenter.keypoints(f, feet)
        for heel, toe in ((p[0], p[1]), (p[2], p[3])):
            if np.isfinite([heel, toe]).all() and min(heel[2], toe[2]) >= person.SEEN:
                votes.append(toe[0] - heel[0])
    if not votes:
        return None
    return 0.0 if np.median(votes) >= 0 else math.pi


def _walking_direction(masks: dict) -> float:
    """Yaw (rad): 0 when the person moves to the right of the image, pi to the left."""
    centres = [(i, np.nonzero(m)[1].mean()) for i, m in sorted(masks.items()) if m.sum() > 100]
    if len(centres) < 2:
        return 0.0
    t, u = np.array(centres).T
    slope = np.polyfit(t, u, 1)[0]
    return 0.0 if slope >= 0 else math.pi


#: Body proportions fitted by init: name -> the BodySize fields scaled together.
SIZE_FACTORS = {
    "trunk girth": ("chest_depth", "chest_width", "pelvis_depth", "pelvis_width"),
    "arm girth": ("upper_arm_radius", "forearm_radius"),
    "leg girth": ("thigh_radius", "shin_radius"),
    "leg length": ("thigh_length", "shin_length"),
}


def _fit_size(height: float, q: np.ndarray, camera: Camera, mask, points=None):
    """Search the body's proportions (SIZE_FACTORS, each within 0.7 to 1.5 of the average)
    on the same score as the pose, for the given standing height.

    ``q`` is the pose fitted on the average body. Returns the [body.size] overrides (m), the
    model and the pose on it.
    """
    score = _scorer(camera, mask, points)
    base = BodySize.from_height(height)
    factors = dict.fromkeys(SIZE_FACTORS, 1.0)

    def build(f):
        dims = {n: round(getattr(base, n) * f[k], 4) for k, ns in SIZE_FACTORS.items() for n in ns}
        # Longer legs at the same height: the pelvis keeps its size, the chest gets shorter.
        hip = dims["thigh_length"] + dims["shin_length"] + base.ankle_height
        dims["waist_height"] = round(hip + base.waist_height - base.hip_height, 4)
        size = BodySize.from_height(height, **dims)
        m = BodyModel.from_size(size)
        qq = q.copy()  # keep the feet on the floor: the pelvis moves with the legs' length
        qq[m.model.jnt_qposadr[m.joint_id("root_z")]] += size.hip_height - base.hip_height
        return dims, m, qq

    best_fit = build(factors)
    best = score(best_fit[1], best_fit[2])[0]
    for step in (0.16, 0.08, 0.04):
        for name in SIZE_FACTORS:
            for sign in (1, -1):
                trial = dict(factors)
                trial[name] = float(np.clip(trial[name] * (1 + sign * step), 0.7, 1.5))
                fit = build(trial)
                s = score(fit[1], fit[2])[0]
                if s > best + 1e-4:
                    factors, best, best_fit = trial, s, fit
    return best_fit


def _scorer(camera: Camera, mask: np.ndarray, points: np.ndarray | None = None):
    """The fit's score of a model and pose: (IoU less a chamfer term and a keypoint term,
    IoU); see _fit. ``points``: a detector's keypoints at the model's sites (S, 3: u, v,
    confidence; NaN where none), or None."""
    import cv2

    seen = np.zeros(0, int)
    if points is not None:
        seen = np.flatnonzero(np.isfinite(points).all(axis=1) & (points[:, 2] >= person.SEEN))
        if len(seen):
            weight = FIT_KEYPOINTS * points[seen, 2] / points[seen, 2].sum()

    to_mask = cv2.distanceTransform((~mask).astype(np.uint8), cv2.DIST_L2, 3)
    mask_rows = np.nonzero(mask)
    maps = {}

    def overlap(model, qq):
        if id(model) not in maps:
            maps.clear()
            maps[id(model)] = RaycastMaps(model)
        d = model.kinematics(qq)
        sil = maps[id(model)](d, camera).body >= 0
        if not sil.any():
            return -1e9, 0.0
        to_model = cv2.distanceTransform((~sil).astype(np.uint8), cv2.DIST_L2, 3)
        chamfer = to_model[mask_rows].mean() + to_mask[sil].mean()
        u = iou(sil, mask)
        score = u - 0.02 * chamfer
        if len(seen):
            uv = camera.project(d.site_xpos[seen])
            miss = np.minimum(np.linalg.norm(uv - points[seen, :2], axis=1), 100.0)
            score -= float(np.sum(weight * miss))
        return score, u

    return overlap


def _fit(model: BodyModel, q: np.ndarray, camera: Camera, mask: np.ndarray, points=None):
    """Coordinate search of the pose (root position and the main joints) on silhouette overlap.

    The score is the IoU less a chamfer term (the mean distance, pixels, from the person's
    pixels to the model's and back), which still tells a limb where to go when it does not
    overlap its image at all.
    """
    scorer = _scorer(camera, mask, points)

    def overlap(qq):
        return scorer(model, qq)

    def score(qq):
        return overlap(qq)[0]

    best = score(q)
    adr = {n: model.model.jnt_qposadr[model.joint_id(n)] for n, _ in FIT_JOINTS}
    # A grid over each joint's range first: a leg hidden behind the other must jump to the
    # other side before it covers anything (the score is not convex in it).
    for _ in range(2):
        for name, _step in FIT_JOINTS:
            lo, hi = model.model.jnt_range[model.joint_id(name)]
            lo, hi = max(lo, -0.6), min(hi, 1.6)
            for value in np.linspace(lo, hi, 9):
                trial = q.copy()
                trial[adr[name]] = value
                s = score(trial)
                if s > best + 1e-4:
                    q, best = trial, s
    moves = [("root_x", 0.05), ("root_z", 0.03), ("root_y", 0.15)]
    for scale in (1.0, 0.5, 0.25):
        improved = True
        rounds = 0
        while improved and rounds < 4:
            improved = False
            rounds += 1
            for name, step in moves:
                a = model.model.jnt_qposadr[model.joint_id(name)]
                for sign in (1, -1):
                    trial = q.copy()
                    trial[a] += sign * step * scale
                    s = score(trial)
                    if s > best + 1e-4:
                        q, best, improved = trial, s, True
            for name, step_deg in FIT_JOINTS:
                for sign in (1, -1):
                    trial = q.copy()
                    trial[adr[name]] += sign * math.radians(step_deg) * scale
                    model.clip_to_range(trial)
                    s = score(trial)
                    if s > best + 1e-4:
                        q, best, improved = trial, s, True
    return q, overlap(q)[1]
