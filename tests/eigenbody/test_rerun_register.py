"""benchmarks/rerun_register.py: a cache of segmentations, register re-run per variant.

A two-case suite (t_pose and hands_on_hips, subject 1, the quick suite's rig)
is cached once; ``base`` must reproduce ``eigenbody.evaluation.run_case`` (what
``eigenbody eval`` runs) exactly, a variant must reach register, and bad
variants must be refused with the argument named.
"""

import dataclasses
import importlib.util
import json
import os
import sys
from pathlib import Path

import numpy as np
import pytest

from capture import EigenbodyError

os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

_PATH = Path(__file__).resolve().parents[2] / "benchmarks" / "rerun_register.py"
_spec = importlib.util.spec_from_file_location("rerun_register", _PATH)
rr = importlib.util.module_from_spec(_spec)
sys.modules["rerun_register"] = rr  # dataclasses look their module up there
_spec.loader.exec_module(rr)

SUITE = {
    "name": "tiny", "description": "two cases for the rerun_register test", "seed": 7,
    "config": {}, "baselines": [],
    "blocks": [{"name": "clean", "poses": ["t_pose", "hands_on_hips"], "subjects": [1],
                "rig": {"n_cameras": 8, "width": 320, "height": 240}, "noise": None}],
}


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    root = tmp_path_factory.mktemp("rerun")
    suite = root / "tiny.json"
    suite.write_text(json.dumps(SUITE))
    out = root / "cache"
    code = rr.main(["cache", "--suite", str(suite), "--out", str(out), "--no-progress"])
    return code, suite, out


def test_cache_writes_a_manifest_and_one_npz_per_case(cache):
    code, _, out = cache
    assert code == 0
    m = json.loads((out / "manifest.json").read_text())
    assert m["format"] == rr.FORMAT and len(m["commit"]) > 0
    assert [c["case"] for c in m["cases"]] == ["clean-t_pose-s1", "clean-hands_on_hips-s1"]
    assert m["config"]["segment"]["fork_chains"] is True and m["given"] == {}
    for c in m["cases"]:
        assert c["stage"] == "done" and (out / "cases" / f"{c['case']}.npz").is_file()


def test_segmentation_round_trips_exactly(cache):
    _, _, out = cache
    _, cached = rr.load_cache(out)
    seg = cached[0].segmentation
    back = rr.segmentation_from_arrays(rr.segmentation_arrays(seg))
    for f in dataclasses.fields(seg):
        a, b = getattr(seg, f.name), getattr(back, f.name)
        if isinstance(a, np.ndarray):
            assert a.dtype == b.dtype and np.array_equal(a, b), f.name
    assert len(back.segments) == len(seg.segments) > 0
    for s, t in zip(seg.segments, back.segments, strict=True):
        for f in dataclasses.fields(s):
            x, y = getattr(s, f.name), getattr(t, f.name)
            assert np.array_equal(np.asarray(x), np.asarray(y)) and type(x) is type(y), f.name
    assert len(back.end_graph.connections) == len(seg.end_graph.connections) > 0
    for c, d in zip(seg.end_graph.connections, back.end_graph.connections, strict=True):
        assert (c.a, c.b) == (d.a, d.b)
        x = [getattr(c, f.name) for f in dataclasses.fields(c) if f.name not in ("a", "b")]
        y = [getattr(d, f.name) for f in dataclasses.fields(d) if f.name not in ("a", "b")]
        assert np.array_equal(x, y, equal_nan=True)  # side_arc_m is NaN for end-cap joins
    assert back.end_graph.breakable == seg.end_graph.breakable


def test_base_reproduces_eval_and_a_variant_reaches_register(cache):
    from eigenbody.evaluation import load_suite, run_case, suite_config

    _, suite_path, out = cache
    res = rr.run_variants(out, ["norefine:junction_region_ratio=0"], progress=False)
    suite = load_suite(str(suite_path))
    config = suite_config(suite)
    keys = ("label_acc_strict", "label_acc_mirror", "reg_correct_strict", "joint_errors_mm",
            "joint_errors_strict_mm", "joints_missing", "curve_mm_mirror")
    for case, row in zip(suite.cases, res["rows"]["base"], strict=True):
        ev = run_case(case, config)[0]  # what eigenbody eval computes for the case
        for k in keys:
            assert ev[k] == row[k], (case.case_id, k)
    assert "on 2 of 2 cases." in res["check"]
    # the variant is applied: without the junction refinement some labels differ
    assert any(b["label_acc_strict"] != v["label_acc_strict"]
               for b, v in zip(res["rows"]["base"], res["rows"]["norefine"], strict=True))
    assert "norefine" in res["text"] and "base" in res["text"]


@pytest.mark.parametrize("variant, needles", [
    ("x:no_such_field=1", ["variant 'x'", "no_such_field"]),
    ("x:junction_region_ratio=abc", ["variant 'x'", "junction_region_ratio", "abc"]),
    ("x:fork_chains=true", ["fork_chains", "segment parameter", "--segment.fork-chains"]),
    ("x:junction_region_ratio=-1", ["junction_region_ratio", "-1"]),
    ("base:trunk_joints=false", ["'base' is reserved"]),
    ("nocolon", ["NAME:field=value"]),
])
def test_bad_variants_are_refused_naming_the_argument(cache, capsys, variant, needles):
    _, _, out = cache
    with pytest.raises(EigenbodyError) as exc:
        rr.run_variants(out, [variant], progress=False)
    for n in needles:
        assert n in str(exc.value), (n, str(exc.value))
    assert rr.main(["run", str(out), variant, "--no-progress"]) == 2
    assert needles[-1] in capsys.readouterr().err


def test_not_a_cache_is_a_clear_error(tmp_path):
    with pytest.raises(EigenbodyError, match="not a register cache"):
        rr.load_cache(tmp_path)


def test_segmentation_with_core_round_trips():
    # a segmentation whose junctions were re-decided carries the chains as grown (Segmentation.core)
    import synth
    from segment import SegmentParams, segment_nodes

    origin, occ, _ = synth.voxelize_body(synth.pose_body(synth.default_subject(), "t_pose"), 0.02)
    idx = np.argwhere(occ).astype(np.int64)
    seg = segment_nodes(idx, origin + 0.02 * idx, SegmentParams(fork_chains=True, junction_solids=True))
    assert seg.core is not None
    back = rr.segmentation_from_arrays(rr.segmentation_arrays(seg))
    assert back.core is not None and back.core.core is None
    for x, y in ((seg, back), (seg.core, back.core)):
        assert np.array_equal(x.segment_id, y.segment_id) and np.array_equal(x.site_t, y.site_t, equal_nan=True)
        assert [len(s.nodes) for s in x.segments] == [len(s.nodes) for s in y.segments]
        for s, t in zip(x.segments, y.segments, strict=True):
            assert np.array_equal(s.curve_world, t.curve_world) and s.length_m == t.length_m
        assert len(x.end_graph.connections) == len(y.end_graph.connections)
    assert not np.array_equal(back.segment_id, back.core.segment_id)
