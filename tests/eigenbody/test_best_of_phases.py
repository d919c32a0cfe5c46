"""``carve.best_of_phases``: run_frame carves, segments and registers on N grids and keeps the most probable."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

import eigenbody.pipeline as pipeline
from eigenbody._grid_phases import registration_log10_p, run_frame_phases
from eigenbody.config import apply_overrides, default_config
from eigenbody.pipeline import FrameResult, run_frame


def _config(**carve):
    return apply_overrides(default_config(), {"carve": {k: str(v) for k, v in carve.items()}}, "test")


def _fake(log10_p_by_margin, calls):
    """A stand-in for run_frame whose registration's log10 P depends on the carve margin only."""

    def fake(rig, frame, config, model=None):
        assert config["carve"].best_of_phases == 1  # each phase is one grid: no recursion
        m = round(config["carve"].margin_m, 6)
        calls.append((m, config["pipeline"].bounds_m))
        lp = log10_p_by_margin[m]
        reg = None if lp is None else SimpleNamespace(ok=True, best=SimpleNamespace(terms={"log10_p": lp}))
        return FrameResult(frame, lp is not None, "done" if lp is not None else "register", f"margin {m}",
                           None, None, reg, np.zeros((0, 3)), np.zeros(0, np.uint8),
                           {"carve": 1.0, "segment": 2.0})

    return fake


def test_the_phase_with_the_most_probable_registration_is_kept(monkeypatch):
    calls = []
    monkeypatch.setattr(pipeline, "run_frame", _fake({0.05: -6.0, 0.055: -13.2, 0.06: -1.3, 0.065: -15.6}, calls))
    res = run_frame_phases(None, "f0", _config(best_of_phases=4), model=object())
    assert [m for m, _ in calls] == [0.05, 0.055, 0.06, 0.065]
    assert res.message.startswith("grid phase 2 of 4 (best registration's log10 P by phase -6.00 / -13.20 / "
                                  "-1.30 / -15.60): margin 0.06")
    assert res.timings_s == {"carve": 4.0, "segment": 8.0}  # the work of all four grids


def test_ties_go_to_the_lowest_phase_and_no_registration_gives_phase_0(monkeypatch):
    calls = []
    monkeypatch.setattr(pipeline, "run_frame", _fake({0.05: -3.0, 0.06: -3.0}, calls))
    res = run_frame_phases(None, "f0", _config(best_of_phases=2), model=object())
    assert res.message.endswith("margin 0.05") and res.ok
    monkeypatch.setattr(pipeline, "run_frame", _fake({0.05: None, 0.06: None}, calls))
    res = run_frame_phases(None, "f0", _config(best_of_phases=2), model=object())
    assert not res.ok and res.message == "no grid phase of 2 registered; phase 0's result: margin 0.05"
    assert registration_log10_p(res) == -math.inf


def test_explicit_bounds_grow_with_the_phase(monkeypatch):
    calls = []
    monkeypatch.setattr(pipeline, "run_frame", _fake({0.05: -1.0, 0.06: -2.0}, calls))
    config = apply_overrides(_config(best_of_phases=2), {"pipeline": {"bounds_m": "-1,-1,0,1,1,2"}}, "test")
    run_frame_phases(None, "f0", config, model=object())
    assert calls[0][1] == pytest.approx((-1, -1, 0, 1, 1, 2))
    assert calls[1][1] == pytest.approx((-1.01, -1.01, -0.01, 1.01, 1.01, 2.01))


def test_run_frame_with_two_phases_returns_the_better_of_the_two_single_grid_runs():
    import synth

    rig = synth.ring_rig(n_cameras=8, width=320, height=240)
    cap = synth.synthesize(pose="kneel", subject=3, rig=rig, frames=1, seed=3, heading_deg=40.0)
    frame = cap.frame(0)
    single = [run_frame(rig, frame, _config(margin_m=m)) for m in (0.05, 0.06)]
    scores = [registration_log10_p(r) for r in single]
    assert all(math.isfinite(s) for s in scores)
    both = run_frame(rig, frame, _config(best_of_phases=2))
    j = int(np.argmax(scores))
    assert both.message.startswith(f"grid phase {j} of 2 ")
    assert both.message.endswith(single[j].message)
    assert np.array_equal(both.grid.origin_m, single[j].grid.origin_m)
    assert np.array_equal(both.labels, single[j].labels)
    assert registration_log10_p(both) == max(scores)
