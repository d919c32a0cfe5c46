"""``eigenbody synth`` writes capture folders that capture reads back."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

import numpy as np
import pytest

import synth
from capture import JOINTS, EigenbodyError, read_capture
from eigenbody.cli import main
from eigenbody.commands import synth as synth_command

pytest.importorskip("pyrender", reason="the synth command renders with pyrender/OSMesa")


def _run(argv):
    """The sub-command alone (building the full CLI parser costs seconds per call)."""
    import argparse

    p = argparse.ArgumentParser(prog="eigenbody synth")
    synth_command.add_arguments(p)
    return synth_command.run(p.parse_args(argv))


@pytest.mark.parametrize("pose", [*synth.POSES, "random", "walk_cycle"])
def test_synth_command_writes_a_readable_capture(pose, tmp_path):
    out = tmp_path / "cap"
    frames = 2 if pose in ("random", "walk_cycle") else 1
    rc = _run(["--pose", pose, "--subject", "3", "--cameras", "2", "--size", "64x48",
               "--frames", str(frames), "--out", str(out), "--no-progress"])
    assert rc == 0
    cap = read_capture(out)
    assert cap.rig.names == ["cam00", "cam01"] and len(cap) == frames
    assert cap.metadata["synth"]["subject"]["seed"] == 3
    for f in cap.frames():
        assert set(f.truth["joints_world"]) == set(JOINTS)
        body = synth.body_from_truth(f.truth)
        for cam in cap.rig:
            m = f.silhouettes[cam.name]
            assert m.shape == (48, 64) and m.any()
            np.testing.assert_array_equal(f.truth["arrays"][f"labels_{cam.name}"] > 0, m)
        pelvis = body.joints_world["pelvis"][None]
        assert body.label_points(pelvis)[0] == 1  # the pelvis joint is in the trunk


def test_synth_command_noise_overwrite_and_errors(tmp_path, capsys):
    out = tmp_path / "cap"
    args = ["--pose", "t_pose", "--cameras", "3", "--size", "48x36", "--out", str(out),
            "--no-progress", "--noise", "drop=1,drop_mode=remove,erode=1"]
    assert _run(args) == 0
    cap = read_capture(out)
    assert len(cap.rig) == 2 and cap.metadata["synth"]["noise"]["erode_px"] == 1
    # Through the real entry point: an existing folder is a one-line error, exit 2.
    assert main(["synth", *args]) == 2
    assert "overwrite" in capsys.readouterr().err
    assert _run([*args, "--overwrite", "--distortion=-0.1,0.01,0,0,0", "--preview",
                 str(tmp_path / "preview.png")]) == 0
    assert read_capture(out).rig[0].has_distortion
    assert (tmp_path / "preview.png").stat().st_size > 1000
    for bad, word in ((["--pose", "moonwalk"], "--pose"), (["--size", "64by48"], "--size"),
                      (["--cameras", "0"], "--cameras"), (["--noise", "blur=2"], "--noise"),
                      (["--distortion", "1,2"], "--distortion"), (["--frames", "x"], "--frames"),
                      (["--subject", "-3"], "--subject")):
        with pytest.raises(EigenbodyError, match=word):
            _run(["--out", str(tmp_path / "x"), "--no-progress", "--size", "32x24", *bad])
    assert not (tmp_path / "x").exists()
