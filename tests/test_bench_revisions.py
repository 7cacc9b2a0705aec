"""tools/bench_revisions.py: two revisions' speed on the same sequences, in one run."""

import shutil
import subprocess

import pytest
from conftest import TOOLS, load_tool


def _in_git_checkout() -> bool:
    if shutil.which("git") is None:
        return False
    done = subprocess.run(["git", "-C", str(TOOLS), "rev-parse", "HEAD"],
                          capture_output=True)  # fmt: skip
    return done.returncode == 0


pytestmark = pytest.mark.skipif(not _in_git_checkout(), reason="needs git and a git checkout")


@pytest.fixture(scope="module")
def tool():
    return load_tool("bench_revisions")


def test_the_same_revision_twice_gives_the_same_poses_and_a_table(tool, synth_seq, capsys):
    seq = synth_seq("walk", frames=8)
    assert tool.main(["HEAD", "HEAD", str(seq), "--params", "walk"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0].startswith("| sequence | HEAD fps (median / all) | HEAD fps"), lines
    cells = [c.strip() for c in lines[2].strip("|").split("|")]
    assert cells[0] == seq.name and cells[-1] == "yes", cells
    for pair in cells[1:3]:  # frames per second, median and all: positive numbers
        median, over_all = (float(x) for x in pair.split("/"))
        assert median > 0 and over_all > 0, pair


def test_an_unknown_revision_or_folder_is_a_one_line_error(tool, synth_seq, tmp_path):
    seq = synth_seq("walk", frames=8)
    with pytest.raises(SystemExit, match="error: git archive no-such-revision"):
        tool.main(["no-such-revision", "HEAD", str(seq)])
    with pytest.raises(SystemExit, match="not a sequence folder"):
        tool.main(["HEAD", "HEAD", str(tmp_path)])
