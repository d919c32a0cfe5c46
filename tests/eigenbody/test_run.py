"""`eigenbody run` / run_capture write every output, atomically, and survive empty frames."""

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from capture import Capture, Frame, read_capture, write_capture
from eigenbody.cli import main

FRAME_FILES = ("summary.json", "labels.npz", "joints.json", "skeleton.json", "mesh.ply",
               "registration.txt", "labels.png", "skeleton_cameras.png", "eigenspace.png",
               "segments.png")


def _digest(root: Path) -> dict:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def capture_dir(tmp_path_factory):
    """One rendered frame and one frame whose silhouettes are empty."""
    import synth

    rig = synth.ring_rig(n_cameras=8, width=320, height=240)
    cap = synth.synthesize(pose="t_pose", subject=1, rig=rig, frames=1, seed=0, heading_deg=30.0)
    frames = list(cap.frames())
    empty = Frame("empty", {c.name: np.zeros((c.height, c.width), bool) for c in rig})
    both = Capture.from_frames(rig, [*frames, empty], dict(cap.metadata))
    root = tmp_path_factory.mktemp("cap") / "capture"
    write_capture(root, both)
    return root


@pytest.fixture(scope="module")
def results(capture_dir, tmp_path_factory):
    before = _digest(capture_dir)
    out = tmp_path_factory.mktemp("res") / "results"
    code = main(["run", str(capture_dir), "--out", str(out), "--workers", "2", "--no-progress"])
    assert _digest(capture_dir) == before, "the input folder was modified"
    return code, out


def test_run_writes_every_output(results, capture_dir):
    code, out = results
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["n_frames"] == 2
    assert (out / "config.toml").is_file()
    trc = (out / "joints.trc").read_text().splitlines()
    assert trc[0].startswith("PathFileType") and len(trc) == 6 + 2  # header + one row a frame
    cap = read_capture(capture_dir)
    for fid in cap.frame_ids[:1]:
        d = out / "frames" / fid
        s = json.loads((d / "summary.json").read_text())
        assert s["ok"], s["message"]
        for name in FRAME_FILES:
            assert (d / name).is_file() and (d / name).stat().st_size > 0, name
        assert set(s["timings_s"]) >= {"carve", "segment", "register", "outputs"}
        with np.load(d / "labels.npz") as z:
            occ, lab = z["occupancy"], z["labels"]
            assert lab.shape == occ.shape and lab.dtype == np.uint8
            assert not lab[~occ].any() and lab[occ].any()
        joints = json.loads((d / "joints.json").read_text())
        assert "joints" in joints
        assert "score" in s  # synth truth travels with the capture


def test_frame_without_structure_says_so_and_run_goes_on(results):
    _, out = results
    s = json.loads((out / "frames" / "empty" / "summary.json").read_text())
    assert s["ok"] is False and s["stage"] == "carve"
    assert s["message"].startswith("carve:")
    run = json.loads((out / "summary.json").read_text())
    assert run["stopped_at"]["carve"] == ["empty"]
    assert run["n_registered"] == 1


def test_existing_results_need_overwrite(results, capture_dir, capsys):
    _, out = results
    before = _digest(out)
    assert main(["run", str(capture_dir), "--out", str(out), "--frames", "empty"]) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert _digest(out) == before


def test_unknown_frame_is_an_error(capture_dir, tmp_path, capsys):
    assert main(["run", str(capture_dir), "--out", str(tmp_path / "o"), "--frames", "nope"]) == 2
    assert "nope" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_bounds_cut_the_carve(capture_dir, results, tmp_path):
    # a box that stops at the knees: no voxel above it is carved, and the summary records it
    _, full = results
    occ_full = np.load(full / "frames" / "000000" / "labels.npz")
    out = tmp_path / "cut"
    assert main(["run", str(capture_dir), "--out", str(out), "--frames", "000000", "--no-progress",
                 "--pipeline.bounds-m=-2,-2,-0.1,2,2,0.5", "--no-pipeline.pictures"]) in (0, 1)
    cut = np.load(out / "frames" / "000000" / "labels.npz")
    top = cut["origin_m"][2] + cut["voxel_size_m"] * (np.argwhere(cut["occupancy"])[:, 2].max() + 0.5)
    assert top <= 0.5 + 1e-9
    assert cut["occupancy"].sum() < 0.5 * occ_full["occupancy"].sum()
    assert json.loads((out / "summary.json").read_text())["config"]["pipeline"]["bounds_m"] == [
        -2.0, -2.0, -0.1, 2.0, 2.0, 0.5]


@pytest.mark.parametrize("value", ["1,2,3", "0,0,1,1,1,0.5"])
def test_bad_bounds_are_an_error(capture_dir, tmp_path, capsys, value):
    assert main(["run", str(capture_dir), "--out", str(tmp_path / "o"), f"--pipeline.bounds-m={value}"]) == 2
    err = capsys.readouterr().err
    assert "--pipeline.bounds-m" in err and "six numbers" in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()
