"""FRF estimation, metrics, reference loader."""

import json

import numpy as np
import pandas as pd
import pytest
from scipy import signal

from hn_drake.analysis.frf import multisine_frf
from hn_drake.analysis.metrics import FEVAL_NAMES, fevals, vaf
from hn_drake.analysis.reference import ReferenceData, load_reference
from hn_drake.perturbation import MultisineSpec

FS = 1000.0
SPEC = MultisineSpec(f_min_hz=0.5, f_max_hz=8.0, num_lines=25, period_s=4.0, rms=1.0)
DELAY_SAMPLES = 20  # 20 ms pure delay


def _system_response(noise=0.0, periods=5, seed=0):
    t = np.arange(0, periods * SPEC.period_s, 1 / FS)
    _, _, u = SPEC.evaluate(t)
    wn, zeta = 2 * np.pi * 3.0, 0.2  # resonance at 3 Hz, in band
    sys = signal.lti([wn**2], [1, 2 * zeta * wn, wn**2])
    _, y, _ = signal.lsim(sys, u, t)
    y = np.roll(y, DELAY_SAMPLES)  # periodic record: a circular shift is an exact delay
    y[:DELAY_SAMPLES] = y[DELAY_SAMPLES]  # (first period is discarded anyway)
    rng = np.random.default_rng(seed)
    y = y + noise * rng.normal(0, np.std(y), len(y))
    w = 2 * np.pi * SPEC.lines_hz()
    _, H = signal.freqresp(sys, w)
    H = H * np.exp(-1j * w * DELAY_SAMPLES / FS)
    return u, y, H


def test_frf_recovers_known_system_gain_and_phase():
    u, y, H = _system_response()
    frf = multisine_frf(u, y, FS, SPEC.lines_hz())
    np.testing.assert_allclose(frf["gain"], np.abs(H), rtol=5e-3)
    phase_err = (frf["phase_deg"] - np.degrees(np.unwrap(np.angle(H))) + 180) % 360 - 180
    assert np.max(np.abs(phase_err)) < 0.5
    np.testing.assert_allclose(frf["coherence"], 1.0, atol=1e-6)


def test_frf_with_noise_lowers_coherence_and_stays_unbiased():
    u, y, H = _system_response(noise=0.5, periods=9)
    frf = multisine_frf(u, y, FS, SPEC.lines_hz())
    assert frf["coherence"].min() < 0.99
    ratio = frf["gain"].to_numpy() / np.abs(H)
    # H1 is unbiased for output noise: the mean ratio over lines stays at 1.
    assert abs(np.mean(ratio) - 1) < 0.02


def test_frf_rejects_short_records():
    u, y, _ = _system_response(periods=1)
    with pytest.raises(ValueError, match="periods"):
        multisine_frf(u, y, FS, SPEC.lines_hz())


def _signals(n=2000, scale=1.0, offset=0.0):
    t = np.arange(n) * 0.01
    rng = np.random.default_rng(0)
    df = pd.DataFrame({"t": t, "t1_vy": np.sin(2 * np.pi * 0.5 * t)})
    for c in ("head_roll", "head_yaw", "head_y", "head_wx", "head_wz", "head_vy"):
        df[c] = rng.normal(size=n)
    out = df.copy()
    for c in df.columns[2:]:
        out[c] = scale * df[c] + offset
    return df, out


def test_metrics_zero_offset_and_gain():
    ref, same = _signals()
    f = fevals(same, ref, transient_s=0.0)
    assert list(f) == list(FEVAL_NAMES)
    assert all(f[k] == 0 for k in ("roll", "yaw", "y", "wroll", "wyaw", "vy"))
    _, off = _signals(offset=0.1)
    f = fevals(off, ref, transient_s=0.0)
    assert f["roll"] == pytest.approx(0.1) and f["vy"] == pytest.approx(0.1)
    # FRF metrics: a pure gain error of 2 gives log10(2) decades and zero phase error.
    t = np.arange(0, 16, 0.01)
    _, _, u = SPEC.evaluate(t)
    base = pd.DataFrame({"t": t, "t1_vy": u, "head_vy": 0.5 * u, "head_wx": np.roll(u, 3),
                         "head_wz": -u, "head_roll": 0 * t, "head_yaw": 0 * t, "head_y": 0 * t})
    doubled = base.copy()
    for c in ("head_vy", "head_wx", "head_wz"):
        doubled[c] = 2 * base[c]
    f = fevals(doubled, ReferenceData(timeseries=base), SPEC.lines_hz(), SPEC.period_s)
    for n in ("vy", "wroll", "wyaw"):
        assert f[f"gain_{n}"] == pytest.approx(np.log10(2), rel=1e-9)
        assert f[f"phase_{n}"] == pytest.approx(0, abs=1e-9)
    assert vaf(base["head_vy"], base["head_vy"]) == pytest.approx(100)


def _write_ref(tmp_path, meta=None, ts=None, frf=None):
    d = tmp_path / "ref"
    d.mkdir()
    if meta is not None:
        (d / "meta.json").write_text(json.dumps(meta) if isinstance(meta, dict) else meta)
    if ts is not None:
        (d / "timeseries.csv").write_text(ts)
    if frf is not None:
        (d / "frf.csv").write_text(frf)
    return d


GOOD_META = {"kind": "human", "description": "test", "sample_rate_hz": 100.0}
GOOD_TS = "t,t1_vy,head_roll\n0,0,0\n0.01,0.1,0.01\n0.02,0.2,0.02\n"


@pytest.mark.parametrize("meta, ts, frf, message", [
    (None, GOOD_TS, None, "meta.json is missing"),
    ("{not json", GOOD_TS, None, "not valid JSON"),
    ({"kind": "martian"}, GOOD_TS, None, "'kind' must be"),
    (GOOD_META, None, None, "neither timeseries.csv nor frf.csv"),
    (GOOD_META, "t1_vy,head_roll\n0,0\n0.1,0\n", None, "missing time column"),
    (GOOD_META, "t,t1_vy,head_rol\n0,0,0\n0.01,0,0\n", None, "unknown column"),
    (GOOD_META, "t,head_roll\n0,0\n0.01,0\n", None, "t1_vy"),
    (GOOD_META, "t,t1_vy\n0,0\n0.01,nan\n0.02,0\n", None, "NaN"),
    (GOOD_META, "t,t1_vy\n0,0\n0.01,0\n0.03,0\n0.04,0\n", None, "not uniformly sampled"),
    ({**GOOD_META, "sample_rate_hz": 50.0}, GOOD_TS, None, "sample rate"),
    (GOOD_META, None, "signal,freq_hz,gain,phase_deg\nvy,1,0,0\n", "gains must be > 0"),
    (GOOD_META, None, "signal,freq_hz,gain,phase_deg\nvz,1,1,0\n", "unknown FRF signal"),
    (GOOD_META, None, "signal,freq_hz,gain\nvy,1,1\n", "missing column"),
])
def test_loader_rejects_bad_reference(tmp_path, meta, ts, frf, message):
    d = _write_ref(tmp_path, meta, ts, frf)
    before = sorted(p.name for p in d.iterdir())
    with pytest.raises(ValueError, match=message):
        load_reference(d)
    assert sorted(p.name for p in d.iterdir()) == before  # nothing written


def test_loader_accepts_good_reference(tmp_path):
    d = _write_ref(tmp_path, GOOD_META, GOOD_TS,
                   "signal,freq_hz,gain,phase_deg,coherence\nvy,1,1.2,-10,0.9\nvy,2,1.1,-20,0.8\n")
    ref = load_reference(d)
    assert ref.kind == "human" and list(ref.frf) == ["vy"]
    assert ref.timeseries["head_roll"].iloc[-1] == pytest.approx(0.02)
