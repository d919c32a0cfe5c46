"""Joint exports: JSON and TRC round trips, TRC layout as OpenSim reads it."""

import numpy as np
import pytest

import register
from capture import JOINTS, EigenbodyError


def _frames(n=3, seed=0):
    rng = np.random.default_rng(seed)
    return [{j: rng.normal(size=3) for j in JOINTS} for _ in range(n)]


def test_json_round_trip(tmp_path, make_seg, human):
    seg, _, _ = make_seg(human("T"), link_m=0.25)
    reg = register.register(seg)
    p = tmp_path / "out" / "joints.json"
    register.write_joints_json(p, reg)
    back = register.read_joints_json(p)
    assert list(back) == [j for j in JOINTS if j in reg.joints_world]
    for k, v in reg.joints_world.items():
        assert np.allclose(back[k], v)
    d = __import__("json").loads(p.read_text())
    assert d["units"] == "m" and d["left_right_confident"] == reg.left_right_confident
    register.write_joints_json(tmp_path / "plain.json", {"neck": [0, 1, 2]})
    assert np.allclose(register.read_joints_json(tmp_path / "plain.json")["neck"], [0, 1, 2])


def test_trc_round_trip_and_layout(tmp_path):
    frames = _frames()
    del frames[1]["left_knee"]  # a joint missing in one frame
    p = tmp_path / "m.trc"
    register.write_trc(p, frames, rate_hz=50.0)
    lines = p.read_text().split("\n")
    assert lines[0].startswith("PathFileType\t4\t(X/Y/Z)\tm.trc")
    keys, vals = lines[1].split("\t"), lines[2].split("\t")
    head = dict(zip(keys, vals, strict=True))
    assert head["Units"] == "mm" and head["NumFrames"] == "3" and head["NumMarkers"] == str(len(JOINTS))
    assert lines[3].startswith("Frame#\tTime\thead_top\t\t\tneck")
    assert lines[4].startswith("\t\tX1\tY1\tZ1\tX2")
    assert lines[5] == ""
    row = lines[6].split("\t")
    assert row[0] == "1" and float(row[1]) == 0.0 and len(row) == 2 + 3 * len(JOINTS)
    assert float(lines[7].split("\t")[1]) == pytest.approx(0.02)
    assert float(row[2]) == pytest.approx(1000 * frames[0]["head_top"][0], abs=1e-3)
    names, times, pts = register.read_trc(p)
    assert names == list(JOINTS)
    assert np.allclose(times, [0, 0.02, 0.04])
    for f, fr in enumerate(frames):
        for m, name in enumerate(names):
            if name in fr:
                assert np.allclose(pts[f, m], fr[name], atol=1e-6)
            else:
                assert np.all(np.isnan(pts[f, m]))


def test_trc_y_up(tmp_path):
    p = tmp_path / "y.trc"
    register.write_trc(p, [{"neck": [1.0, 2.0, 3.0]}], rate_hz=1)
    q = tmp_path / "yup.trc"
    register.write_trc(q, [{"neck": [1.0, 2.0, 3.0]}], rate_hz=1, y_up=True)
    assert np.allclose(register.read_trc(p)[2][0, 0], [1, 2, 3])
    assert np.allclose(register.read_trc(q)[2][0, 0], [1, 3, -2])


def test_writer_errors(tmp_path):
    with pytest.raises(EigenbodyError, match="rate_hz"):
        register.write_trc(tmp_path / "a.trc", _frames(1), rate_hz=0)
    with pytest.raises(EigenbodyError, match="non-empty"):
        register.write_trc(tmp_path / "a.trc", [], rate_hz=10)
    with pytest.raises(EigenbodyError, match="3 numbers"):
        register.write_trc(tmp_path / "a.trc", [{"neck": [1, 2]}], rate_hz=10)
    with pytest.raises(EigenbodyError, match="not found"):
        register.read_trc(tmp_path / "none.trc")
    bad = tmp_path / "bad.trc"
    bad.write_text("hello\n")
    with pytest.raises(EigenbodyError, match="not a TRC"):
        register.read_trc(bad)
    j = tmp_path / "j.json"
    j.write_text("{}")
    with pytest.raises(EigenbodyError, match="eigenbody-joints"):
        register.read_joints_json(j)
