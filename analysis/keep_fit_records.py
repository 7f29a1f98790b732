"""Keeps a ranking's fits as small committed records: each fit folder's best.json (and
the CMA-ES one a polish kept, best_cma.json) and its archive's objective column, which is
what ``analysis/rank_hypotheses.py --finished-only`` and the convergence figure read.
The full archives (every candidate's Fevals, ~1.2 kB an evaluation) and checkpoints stay
in the run folder.

    python analysis/keep_fit_records.py runs/r10 bench/ranking_fits
"""

from __future__ import annotations

import argparse
import re
import shutil
from pathlib import Path

import pandas as pd

from hn_drake.errors import InputError

KEPT_COLUMNS = ["eval", "generation", "objective", "ok"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", type=Path, help="folder of <config>_s<seed> fit folders")
    ap.add_argument("out", type=Path)
    args = ap.parse_args(argv)
    # a ranking's fits only (<config>_s<seed>), not a drive selection's folders
    folders = sorted(p.parent for p in args.runs.glob("*_s*/best.json")
                     if re.fullmatch(r".+_s\d+", p.parent.name))
    if not folders:
        raise InputError(f"{args.runs}: no finished fit (<config>_s<seed>/best.json)")
    for src in folders:
        dst = args.out / src.name
        dst.mkdir(parents=True, exist_ok=True)
        for name in ("best.json", "best_cma.json"):
            if (src / name).is_file():
                shutil.copyfile(src / name, dst / name)
        arch = pd.read_csv(src / "archive.csv", keep_default_na=False)
        arch[KEPT_COLUMNS].to_csv(dst / "archive.csv", index=False)
        print(f"{src} -> {dst} ({len(arch)} evaluations)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
