import json
import subprocess
import sys

import numpy as np
import pytest

from capture import Camera, Capture, EigenbodyError, Frame, Rig, read_capture, write_capture


def small_capture(n_frames=2):
    rng = np.random.default_rng(0)
    cams = []
    for i in range(3):
        a = 2 * np.pi * i / 3
        R = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1.0]])
        cams.append(Camera(f"cam{i}", [[500, 0, 80], [0, 500, 60], [0, 0, 1]],
                           [0.01, 0, 0, 0, 0], 160, 120, R, [0.1 * i, 0, 3]))
    rig = Rig(tuple(cams))
    frames = []
    for f in range(n_frames):
        sil = {c.name: rng.random((120, 160)) > 0.5 for c in cams}
        truth = {"joints": {"neck": [0.0, 0.1, 1.5]}, "arrays": {"x": np.arange(4.0)}}
        frames.append(Frame(f"{f:06d}", sil, truth=truth))
    return Capture.from_frames(rig, frames, {"provenance": {"tool": "test"}})


def test_round_trip(tmp_path):
    cap = small_capture()
    write_capture(tmp_path / "cap", cap)
    back = read_capture(tmp_path / "cap")
    assert back.frame_ids == cap.frame_ids
    assert back.rig.names == cap.rig.names
    assert back.metadata["provenance"] == {"tool": "test"}
    for a, b in zip(cap.rig, back.rig, strict=True):
        np.testing.assert_array_equal(a.K, b.K)
        np.testing.assert_array_equal(a.R, b.R)
        np.testing.assert_array_equal(a.t, b.t)
        np.testing.assert_array_equal(a.dist, b.dist)
    for fid in cap.frame_ids:
        fa, fb = cap.frame(fid), back.frame(fid)
        for n in cap.rig.names:
            np.testing.assert_array_equal(fa.silhouettes[n], fb.silhouettes[n])
        assert fb.truth["joints"] == {"neck": [0.0, 0.1, 1.5]}
        np.testing.assert_array_equal(fb.truth["arrays"]["x"], np.arange(4.0))


def test_refuses_to_overwrite_and_leaves_no_temp(tmp_path):
    cap = small_capture(1)
    write_capture(tmp_path / "cap", cap)
    with pytest.raises(EigenbodyError, match="not empty"):
        write_capture(tmp_path / "cap", cap)
    write_capture(tmp_path / "cap", cap, overwrite=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cap"]


def test_mask_wrong_size_in_memory():
    cap = small_capture(1)
    f = cap.frame(0)
    sil = dict(f.silhouettes)
    sil["cam1"] = np.zeros((10, 10), bool)
    with pytest.raises(EigenbodyError, match="camera 'cam1' is 10x10, expected .*160x120"):
        Capture.from_frames(cap.rig, [Frame("x", sil)])


@pytest.fixture
def folder(tmp_path):
    write_capture(tmp_path / "cap", small_capture(1))
    return tmp_path / "cap"


def test_mask_wrong_size_on_disk(folder):
    import cv2

    p = folder / "silhouettes" / "cam2" / "000000.png"
    cv2.imwrite(str(p), np.zeros((50, 60), np.uint8))
    with pytest.raises(EigenbodyError, match=r"cam2.*000000\.png.*60x50"):
        read_capture(folder).frame(0)


def test_missing_silhouette_file(folder):
    p = folder / "silhouettes" / "cam0" / "000000.png"
    p.unlink()
    with pytest.raises(EigenbodyError, match=r"000000\.png: silhouette not found"):
        read_capture(folder).frame("000000")


def test_corrupt_image(folder):
    p = folder / "silhouettes" / "cam0" / "000000.png"
    p.write_bytes(b"not a png at all")
    with pytest.raises(EigenbodyError, match="cannot decode"):
        read_capture(folder).frame(0)


def test_unknown_version(folder):
    meta = json.loads((folder / "capture.json").read_text())
    meta["version"] = 99
    (folder / "capture.json").write_text(json.dumps(meta))
    with pytest.raises(EigenbodyError, match="unknown format version 99"):
        read_capture(folder)


def test_truncated_json(folder):
    text = (folder / "rig.json").read_text()
    (folder / "rig.json").write_text(text[: len(text) // 2])
    with pytest.raises(EigenbodyError, match=r"rig\.json: rig description is not valid JSON.*truncated"):
        read_capture(folder)


def test_bad_rotation_in_file_names_camera_and_file(folder):
    rig = json.loads((folder / "rig.json").read_text())
    rig["cameras"][1]["R"][0][0] = 2.0
    (folder / "rig.json").write_text(json.dumps(rig))
    with pytest.raises(EigenbodyError, match=r"camera 'cam1' \(.*rig\.json\).*orthonormal"):
        read_capture(folder)


def test_nan_in_file(folder):
    rig = json.loads((folder / "rig.json").read_text())
    rig["cameras"][0]["K"][0][0] = float("nan")
    (folder / "rig.json").write_text(json.dumps(rig))
    with pytest.raises(EigenbodyError, match="K has a non-finite"):
        read_capture(folder)


def test_missing_folder(tmp_path):
    with pytest.raises(EigenbodyError, match="capture folder not found"):
        read_capture(tmp_path / "nope")


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "eigenbody", *args], capture_output=True, text=True)


@pytest.mark.parametrize("breakage", ["version", "truncate", "rotation", "nan", "mask", "missing"])
def test_cli_bad_input_one_line_nonzero(folder, breakage):
    import cv2

    if breakage == "version":
        meta = json.loads((folder / "capture.json").read_text())
        meta["version"] = 7
        (folder / "capture.json").write_text(json.dumps(meta))
    elif breakage == "truncate":
        (folder / "capture.json").write_text('{"format": "eigenbody-capture", "vers')
    elif breakage in ("rotation", "nan"):
        rig = json.loads((folder / "rig.json").read_text())
        rig["cameras"][0]["R" if breakage == "rotation" else "K"][0][1] = (
            0.5 if breakage == "rotation" else float("nan"))
        (folder / "rig.json").write_text(json.dumps(rig))
    elif breakage == "mask":
        cv2.imwrite(str(folder / "silhouettes" / "cam0" / "000000.png"), np.zeros((5, 5), np.uint8))
    elif breakage == "missing":
        (folder / "rig.json").unlink()
    r = _cli("inspect", str(folder))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("eigenbody: error: ")
    assert "Traceback" not in r.stderr
