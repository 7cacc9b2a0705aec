"""mjtrack: 3-D human motion tracking in monocular video with an articulated MuJoCo body.

A re-implementation of Yamamoto, Kawada, Kondo and Koshikawa, "Human Motion Analysis Based on a
Robot Arm Model" (1995): joint velocities are estimated from spatio-temporal image gradients
through the model's point Jacobians, frame by frame.
"""

import os

# MuJoCo reads its OpenGL backend once, on import: default to headless EGL.
os.environ.setdefault("MUJOCO_GL", "egl")
# The tracker's matrices are small (a few thousand by at most a few dozen): BLAS threads cost
# more than they give, and a lot when another process is busy. (Read when numpy is imported.)
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
# A damaged video is reported once, as mjtrack's own error, not as ffmpeg's chatter.
os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")
os.environ.setdefault("OPENCV_LOG_LEVEL", "ERROR")

__version__ = "0.1.0"
