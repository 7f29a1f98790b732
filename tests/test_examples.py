"""The analysis/ example that builds a custom diagram runs (public API of AddHeadNeck)."""

import importlib.util
from pathlib import Path


def test_custom_diagram_example_runs(capsys):
    path = Path(__file__).resolve().parents[1] / "analysis" / "custom_diagram.py"
    spec = importlib.util.spec_from_file_location("custom_diagram", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.main(duration=1.0)
    assert "PD-controlled head roll" in capsys.readouterr().out
