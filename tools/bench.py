"""The benchmark tables (a wrapper of ``mjtrack bench``): accuracy and speed, printed as Markdown.

    python tools/bench.py --suite procedural            # 4 motions x 2 sizes x paper/full, 300 frames
    python tools/bench.py --suite mocap                  # shared clips x sizes x conditions + comparisons
    python tools/bench.py --suite procedural --sizes 320x240 --frames 90 --markdown bench.md

Medians are over the frames of one run, so the figures of one table compare with each other.
"""

import sys

from mjtrack.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", *sys.argv[1:]]))
