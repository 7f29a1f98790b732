"""The analysis/ scripts: each one loads against the package's current layout, and the
example that builds a custom diagram runs (public API of AddHeadNeck)."""

import importlib.util
import re
from pathlib import Path

import numpy as np
import pytest

from hn_drake import Scenario, simulate

ANALYSIS = Path(__file__).resolve().parents[1] / "analysis"


def _load(path: Path):
    spec = importlib.util.spec_from_file_location(path.stem, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)  # module level only: each script's main is guarded
    return mod


@pytest.mark.parametrize("path", sorted(ANALYSIS.glob("*.py")), ids=lambda p: p.name)
def test_every_analysis_script_loads(path):
    # a script importing a name the package moved (twin_experiment.py imported
    # feature_importance from hn_drake.importance after it moved to hn_drake.analysis)
    # fails here, not in a user's hands
    assert callable(_load(path).main)


def test_custom_diagram_example_runs(capsys):
    mod = _load(ANALYSIS / "custom_diagram.py")
    mod.main(duration=1.0)
    found = re.search(r"PD-controlled head roll over 1 s: RMS ([0-9.]+) deg",
                      capsys.readouterr().out)
    assert found
    # The PD (20 N m/rad toward the initial posture) adds to the neck's stiffness, so the
    # head rolls less than on the passive neck under the same multisine; a PD of the wrong
    # sign, or one not wired to the plant, would not (0.43 vs 0.78 deg measured).
    passive = simulate(Scenario.lateral(config="passive", duration=1.0)).signals["head_roll"]
    assert 0 < float(found.group(1)) < 0.8 * np.degrees(np.std(passive))
