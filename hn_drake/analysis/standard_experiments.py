"""A configuration on the standard experiments (issue 28, "stable by construction"): the
60 s lateral, fore-aft, roll and yaw multisines, the 5 s posture and every built-in drive,
each checked for bounded posture and no joint-limit warning, beside its linearised closed
loop's spectral radius.  ``analysis/ship_fits.py`` ships only a fit that passes;
``bench/shipped_stability.py`` tables every shipped configuration."""

from __future__ import annotations

import numpy as np

#: The multisine experiments (``Scenario`` constructors), beside the posture and drives.
EXPERIMENTS = ("lateral", "anterior_posterior", "roll", "yaw")


def standard_experiments(name: str, duration_s: float = 60.0,
                         stop_at_first_failure: bool = False) -> list[dict]:
    """A row per experiment of configuration ``name``: the largest |q| [deg], the head's
    drift (|head roll|, |head pitch| over the last 10 s against the first 10 s), the
    run's warnings and "bounded" (every joint inside its SDF limit, no warning)."""
    from hn_drake.linear import linearize
    from hn_drake.scenario import Scenario
    from hn_drake.simulate import simulate
    from hn_drake.vehicle import MANOEUVRES

    out = []
    rho = linearize(Scenario.lateral(name, duration=10.0)).spectral_radius
    scenarios = {e: getattr(Scenario, e)(name, duration=duration_s) for e in EXPERIMENTS}
    scenarios["posture"] = Scenario.posture(name, duration=5.0)
    drives = {m: Scenario.vehicle(m, config=name) for m in MANOEUVRES.names()}
    # looking for the first failure: the drives first (where a fit's drift shows, in a
    # fraction of the multisines' 4 x 60 s)
    scenarios = {**drives, **scenarios} if stop_at_first_failure else {**scenarios, **drives}
    for label, sc in scenarios.items():
        res = simulate(sc)
        s = res.signals
        q = np.degrees(s[[c for c in s.columns if c.startswith("q_")]].to_numpy())
        n10 = min(1000, len(s) // 3)
        drift = {a: float(np.max(np.abs(np.degrees(s[f"head_{a}"].to_numpy()[-n10:])))
                          - np.max(np.abs(np.degrees(s[f"head_{a}"].to_numpy()[:n10]))))
                 for a in ("roll", "pitch")}
        out.append({"configuration": name, "experiment": label, "spectral_radius": rho,
                    "max_abs_q_deg": float(np.max(np.abs(q))),
                    "head_roll_drift_deg": drift["roll"],
                    "head_pitch_drift_deg": drift["pitch"],
                    "warnings": "; ".join(res.warnings),
                    "bounded": not res.warnings})
        if stop_at_first_failure and res.warnings:
            break
    return out
