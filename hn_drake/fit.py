"""Fit a CNS hypothesis to human FRF point sets (CMA-ES, ``hn_drake.analysis.human_fit``).

    python -m hn_drake.fit --config muscle --data latec[,b8ec] --out DIR

Writes DIR/archive.csv (every evaluation), DIR/checkpoint.pkl (after every generation),
and when done DIR/best.json (parameters, provenance, final Fevals), DIR/configuration.json
(the best candidate as a configuration: run it with any command's --config
DIR/configuration.json) and DIR/figures/convergence.png.  --resume continues a killed
fit; a new fit into a folder holding one is refused (nothing is deleted).

Only the sets marked for fitting (LatEC, B8EC) are accepted; the others stay for
validation.  Progress: the generation's best and the best so far (CMA-ES samples around
its mean, so a generation's best may be worse than an earlier one).
"""

from __future__ import annotations

import sys

from hn_drake.cli import (
    ArgumentParser,
    add_mode_argument,
    add_neck_argument,
    out_folder,
    positive_float,
    positive_int,
    run_cli,
    split_configs,
    status,
)
from hn_drake.errors import InputError


def parser() -> ArgumentParser:
    ap = ArgumentParser("hn_drake.fit", __doc__)
    ap.add_argument("--config", default="muscle",
                    help="configuration to fit: a registered name (muscle, muscle_uneck_his, "
                         "pid, ...) or a configuration.json")
    ap.add_argument("--data", default="latec",
                    help="point sets to fit, comma-separated (latec, b8ec)")
    ap.add_argument("--out", type=out_folder, required=True, help="output folder")
    ap.add_argument("--budget", type=positive_int, default=48, help="evaluations")
    ap.add_argument("--popsize", type=positive_int, default=8, help="CMA-ES population")
    ap.add_argument("--sigma0", type=positive_float, default=0.3,
                    help="initial CMA-ES step [decades]")
    ap.add_argument("--seed", type=int, default=1, help="CMA-ES seed")
    ap.add_argument("--stall-generations", type=int, default=20,
                    help="stop when the best objective improved by less than "
                         "--stall-rtol over this many generations (0: the budget and "
                         "CMA-ES's own tolerances only)")
    ap.add_argument("--stall-rtol", type=positive_float, default=1e-3,
                    help="relative improvement of the stopping rule")
    add_mode_argument(ap)
    add_neck_argument(ap)
    from hn_drake.analysis.human_fit import EVALUATORS

    ap.add_argument("--evaluator", default="auto", choices=EVALUATORS,
                    help="a candidate's FRF at the points: time (a simulation), linear "
                         "(the linearised closed loop, exact for small motions; its poles "
                         "reject an unstable candidate; refused where the amplitude "
                         "leaves the linear regime) or auto (linear with --neck paper, "
                         "else time); the best is re-checked in the time domain")
    ap.add_argument("--fit-neck", action="store_true",
                    help="also fit the passive neck of the sets' planes (roll stiffness "
                         "and damping; pitch damping), in sourced ranges")
    ap.add_argument("--no-drive-check", action="store_true",
                    help="keep a candidate whose linear loop drifts out of its joint limits "
                         "on a built-in drive (hn_drake.analysis.drive_check; the linear "
                         "evaluator's check, on by default; a fit made before it resumes "
                         "either way)")
    ap.add_argument("--drive-room-ratio", type=positive_float, default=None,
                    help="reject a candidate whose predicted deflection on a drive exceeds "
                         "this multiple of its room to a joint limit (default "
                         "hn_drake.analysis.drive_check.REJECT_RATIO, a screen for drift; "
                         "1.0: within the limits as the linear loop predicts them)")
    ap.add_argument("--hard-drive-rule", action="store_true",
                    help="score a candidate the drive check rejects like any failure (the "
                         "rule before round 10) instead of graded by how far it exceeds "
                         "the bound (hn_drake.analysis.drive_check.rejected_score)")
    ap.add_argument("--workers", type=positive_int, default=1, help="local processes")
    ap.add_argument("--dask", default=None, help="Dask scheduler address (tcp://host:port)")
    ap.add_argument("--resume", action="store_true",
                    help="continue from DIR/checkpoint.pkl (same options as the first run; "
                         "--budget may be raised, and a finished fit's best.json is kept "
                         "as best_at_N.json)")
    ap.add_argument("--finish", action="store_true",
                    help="write best.json and the figure from DIR/archive.csv as it is "
                         "(a fit stopped early), evaluating nothing")
    return ap


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    return run_cli(lambda: _run(args))


def _run(args) -> int:
    from hn_drake.analysis.human_fit import FitRun, FitSpec
    from hn_drake.runtime import dask_mapper, process_pool_mapper

    if args.dask and args.workers > 1:
        raise InputError("--workers and --dask: choose one")
    config, = split_configs(args.config)
    spec = FitSpec(config=config, sets=[s.strip() for s in args.data.split(",")],
                   mode=args.mode, neck=args.fit_neck,
                   neck_set=args.neck, evaluator=args.evaluator,
                   drive_check=not args.no_drive_check,  # checked before writing
                   drive_graded=not args.hard_drive_rule,
                   **({} if args.drive_room_ratio is None
                      else {"drive_room_ratio": args.drive_room_ratio}))
    run = FitRun(spec, args.out, budget=args.budget, popsize=args.popsize,
                 sigma0=args.sigma0, seed=args.seed,
                 stall_generations=args.stall_generations, stall_rtol=args.stall_rtol)
    if args.finish:
        res = run.finish_from_checkpoint()
        print(f"best objective {res['objective']:.4g} after {res['evaluations']} "
              f"evaluations (stopped early); wrote {args.out}/best.json")
        return 0
    mapper = (dask_mapper(args.dask) if args.dask else
              process_pool_mapper(args.workers) if args.workers > 1 else None)
    best = [float("inf")]

    def progress(gen, n_eval, gen_best, wall_s):
        best[0] = min(best[0], gen_best)
        print(f"generation {gen}: {n_eval} evaluations, best so far {best[0]:.4g} "
              f"(this generation's best {gen_best:.4g}), {wall_s:.0f} s", file=sys.stderr,
              flush=True)

    from hn_drake.simulate import prepare

    prepare(status=status)
    try:
        res = run.run(resume=args.resume, mapper=mapper, progress=progress)
    finally:
        if mapper is not None:
            mapper.close()
    print(f"best objective {res['objective']:.4g} (defaults {res['objective_defaults']:.4g}) "
          f"after {res['evaluations']} evaluations, {res['wall_s']:.0f} s; stopped by "
          f"{res['stop'].get('reason', '?')}")
    for k, v in res["parameters"].items():
        print(f"  {k:16s} {v:10.4g}")
    print(f"wrote {args.out}/ (archive.csv best.json configuration.json "
          "figures/convergence.png); run the best candidate with --config "
          f"{args.out}/configuration.json")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
