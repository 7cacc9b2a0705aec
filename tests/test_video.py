"""The shared real video, from a clean start (skipped where ../shared/data is absent)."""

import re

import numpy as np
import pytest
from conftest import SHARED_DATA

from mjtrack.init import initialise
from mjtrack.result import model_of
from mjtrack.run import run_sequence
from mjtrack.sequence import Sequence

WALK = SHARED_DATA / "video" / "sports2d_demo4_walk_turn_back_side_view.mp4"


def test_the_shared_walk_faces_the_way_the_person_does(tmp_path):
    """She walks out to the left facing left (yaw 180 degrees; later she walks back
    backwards, still facing left). From init's fit, tracked over four seconds of the way out
    at 640 wide, the model faces her way (20 degrees in the median, 45 at worst: without the
    heading prior it drifted 46 and 80 toward the camera) and covers her silhouette."""
    if not WALK.exists():
        pytest.skip(f"{WALK} is absent (the shared data is beside the checkout on CI machines)")
    (tmp_path / WALK.name).symlink_to(WALK)
    initialise(tmp_path, foreground="background")
    settings = tmp_path / "sequence.toml"
    settings.write_text(re.sub(r"work_size = \d+", "work_size = 640", settings.read_text()))
    res = run_sequence(Sequence(tmp_path), frames=list(range(50, 171)), direction="forward",
                       warn=lambda message: None)  # fmt: skip
    r = res.arrays
    model = model_of(r)
    yaw = np.degrees(r["qpos"][:, model.model.jnt_qposadr[model.joint_id("root_yaw")]])
    off = np.abs(yaw % 360 - 180)  # degrees from facing -x (left in the image)
    assert np.median(off) < 20 and off.max() < 45
    assert np.mean(r["support"][1:]) > 0.7  # the silhouette IoU the tracker logs
    assert not np.any(r["status"] == "lost")
