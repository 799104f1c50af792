"""Write the plant variants of the paper's Fig. 16 (Je and Be changed by +-10 %) into models/.

Reproduces the plants of Fig. 16 ("Simulation results under changing parameters (Je and Be are
changed by 10 %)"): the four combinations of Je x 1.1 or x 0.9 and Be x 1.1 or x 0.9, made from
models/feed_drive_xy.xml by editing its XML elements (twin/plant/model_files.py says how, and why not
with MjSpec). The files are committed; rerun this after changing the shipped model.

    python scripts/make_variants.py
"""

from __future__ import annotations

import sys

from twin.plant.feed_drive import FeedDrive
from twin.plant.model_files import write_variants


def main() -> int:
    for path in write_variants():
        described = ", ".join(f"{p.name} Je {p.Je:.3f} N s^2/m, Be {p.Be:.3f} N s/m" for p in FeedDrive(path).params)
        print(f"{path.name}: {described}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
