"""Ships the human-fitted configurations (data/fitted/<name>.json) from joint fits: for
each of ``hn_drake.analysis.human_fit.HUMAN_CONFIGURATIONS`` the seed with the lowest
objective among OUT/<base>_s<seed>/ (``analysis/rank_hypotheses.py``'s folders) that runs
every standard experiment within its joint limits (``shipping.ship_best``; where none
does, the shipped record is kept and that is said), with the other seeds' results and the
identifiability in its record; then data/fitted/comparison.csv
(every shipped configuration and its base, by name, in the time domain: LatEC, B8EC and
B1EC, in or out of sample).

    python analysis/ship_fits.py --from runs/joint [--names muscle_human,pid_human]
        [--room-ratios 0.9,0.85,0.8]

With ``--room-ratios``, a configuration none of whose seeds passes is shipped from its
seeds' archives under those ever tighter linear drive bounds
(``shipping.ship_within_drives``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pandas as pd

from hn_drake.analysis.human_fit import FITTED_DIR, HUMAN_CONFIGURATIONS
from hn_drake.analysis.shipping import comparison_rows, ship_within_drives


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--from", dest="src", type=Path)
    ap.add_argument("--names", default=",".join(HUMAN_CONFIGURATIONS))
    ap.add_argument("--room-ratios", default="",
                    help="comma-separated tighter drive bounds to select from the archives "
                         "where no seed's best passes (e.g. 0.9,0.85,0.8)")
    ap.add_argument("--comparison-only", action="store_true",
                    help="only write comparison.csv from the shipped records")
    args = ap.parse_args(argv)
    for name in [] if args.comparison_only else args.names.split(","):
        base = HUMAN_CONFIGURATIONS[name]
        if args.src is None:
            raise SystemExit("--from DIR: the joint fits' folder")
        folders = sorted(d for d in args.src.glob(f"{base}_s*") if (d / "best.json").is_file()
                         and d.name[len(base) + 2:].isdigit())
        if not folders:
            raise SystemExit(f"{name}: no finished fit of {base} in {args.src}")
        ratios = [float(r) for r in args.room_ratios.split(",") if r]
        data = ship_within_drives(name, folders, ratios)
        if data.get("shipped") is False:
            print(f"{name}: NOT shipped (the shipped record kept): no seed runs every "
                  f"standard experiment within its joint limits: {data['steps']}")
            continue
        fit = data["provenance"]["fits"][0]
        print(f"{name}: from seed {fit['seed']} (objective {fit['objective']:.4g}, "
              f"{len(folders)} seeds; passed over: "
              f"{data['provenance']['standard_experiments']['rejected_seeds']})")
    rows = []
    for name, base in HUMAN_CONFIGURATIONS.items():
        if not (FITTED_DIR / f"{name}.json").is_file():
            continue
        sets = json.loads((FITTED_DIR / f"{name}.json").read_text())["provenance"]["sets"]
        rows += [comparison_rows(f"{base} (defaults)", base, None, []),
                 comparison_rows(name, name, None, sets)]
    pd.concat(rows, ignore_index=True).to_csv(FITTED_DIR / "comparison.csv", index=False)
    print(f"wrote {FITTED_DIR / 'comparison.csv'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
