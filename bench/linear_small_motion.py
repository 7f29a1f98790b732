"""The linear FRF in the small-motion limit, on the curves ``linear_exactness.py`` left
outside 0.01 decade / 1 deg at a tenth of the RMS with eight periods.

For each (configuration, plane): the linear FRF against the time-domain multisine FRF at
``--scales`` x the default RMS (the nonlinear distortion falls as RMS^2: a linearisation
error would not) and with ``--periods`` periods, all but the last discarded (a transient
of a slow mode falls with the time discarded, not with the amplitude: the loops' slowest
time constants are 14-54 s, ``linear_poles.md``).  Writes
bench/linear_small_motion.json/.md.

    python bench/linear_small_motion.py [--cases muscle_human:pitch,...] [--scales 0.1,0.03]
                                        [--periods 8,24] [--name linear_small_motion]

The README's second table: every (configuration, plane) outside the goal at the default
RMS in ``linear_exactness.md``, at the default RMS with eight periods (``--scales 1
--periods 8 --name linear_default_settled``): what is left is the model's nonlinearity.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
from pathlib import Path

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))
import linear_exactness as LE  # noqa: E402  (its scenarios, planes and specs)

CASES = "muscle_human:pitch,muscle_uneck_his:fore_aft"


def run(cases: list[tuple[str, str]], scales, periods) -> list[dict]:
    from hn_drake.analysis.human_fit import HUMAN_SPEC

    rows = []
    for (config, plane), n in itertools.product(cases, periods):
        lin = None  # one linear loop for every scale (it does not depend on the RMS)
        for k in scales:
            more, lin = LE.long_rows(config, plane, HUMAN_SPEC, k, n, lin)
            rows += more
    return rows


def markdown(rows: list) -> str:
    lines = ["# The linear FRF in the small-motion limit (`python bench/linear_small_motion.py`)",
             "", "Worst |log10 gain ratio| [decade] / |phase difference| [deg], linear "
             "(fast) vs time domain, lines 0.2-8 Hz; all periods but the last discarded.", "",
             "| configuration | plane | signal | x default RMS | periods | worst | within "
             "0.01 / 1 |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        ok = r["max_abs_dlog10"] <= 0.01 and r["max_abs_dphase_deg"] <= 1.0
        lines.append(f"| {r['configuration']} | {r['plane']} | {r['signal']} | "
                     f"{r['rms_scale']:g} | {r['periods']} | {r['max_abs_dlog10']:.1e} / "
                     f"{r['max_abs_dphase_deg']:.2g} | {'yes' if ok else 'no'} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default=CASES, help="CONFIG:PLANE, comma-separated")
    ap.add_argument("--scales", default="0.1,0.03")
    ap.add_argument("--periods", default="8,24")
    ap.add_argument("--name", default="linear_small_motion",
                    help="the output files' stem in bench/ (.json, .md)")
    args = ap.parse_args(argv)
    from hn_drake.simulate import prepare

    prepare()
    cases = [tuple(c.split(":")) for c in args.cases.split(",")]
    rows = run(cases, [float(s) for s in args.scales.split(",")],
               [int(p) for p in args.periods.split(",")])
    (HERE / f"{args.name}.json").write_text(json.dumps(rows, indent=2) + "\n")
    (HERE / f"{args.name}.md").write_text(markdown(rows))
    print(markdown(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
