# ruff: noqa: I001  (mjtrack first: it sets MUJOCO_GL and the BLAS threads before numpy loads)
import mjtrack  # noqa: F401

from pathlib import Path

import pytest

SHARED_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"
TOOLS = Path(__file__).resolve().parents[1] / "tools"


def load_tool(name: str):
    """The module of ``tools/<name>.py`` (the tools are scripts, not a package)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, TOOLS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="session")
def body_model():
    from mjtrack.model import BodyModel

    return BodyModel.from_size()


@pytest.fixture(scope="session")
def synth_seq(tmp_path_factory):
    """Make (and cache for the session) a synthetic sequence folder."""
    cache = {}

    def make(motion="walk", frames=20, size=(320, 240), **kw):
        key = (motion, frames, size, tuple(sorted(kw.items())))
        if key not in cache:
            from mjtrack.synth import synthesise

            out = tmp_path_factory.mktemp(f"{motion}{frames}")
            synthesise(
                out / "seq", motion=motion, frames=frames, width=size[0], height=size[1], **kw
            )
            cache[key] = out / "seq"
        return cache[key]

    return make
