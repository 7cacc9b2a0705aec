"""Write the bundled models, mjcf/human.xml and mjcf/scene.xml, from the default body dimensions.

python tools/make_mjcf.py
"""

from pathlib import Path

from mjtrack.body import body_xml, scene_xml

MJCF = Path(__file__).resolve().parents[1] / "mjcf"

if __name__ == "__main__":
    (MJCF / "human.xml").write_text(body_xml())
    (MJCF / "scene.xml").write_text(scene_xml("human.xml"))
    print(f"wrote {MJCF / 'human.xml'} and {MJCF / 'scene.xml'}")
