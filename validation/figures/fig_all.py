"""Draw every redrawn paper figure (each ``fig<NN>_*.py`` of this folder).

Run: python validation/figures/fig_all.py [--out DIR]
"""
import importlib
from pathlib import Path

import fig_common as fc

#: the figure scripts, found by name so that a new one is drawn too
SCRIPTS = sorted(p.stem for p in Path(__file__).resolve().parent.glob("fig[0-9]*.py"))


def main(out=fc.FIG_DIR):
    for name in SCRIPTS:
        importlib.import_module(name).main(out)


if __name__ == "__main__":
    fc.run(main)
