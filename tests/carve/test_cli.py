import argparse
import json

import numpy as np
import pytest
import trimesh

from capture import Capture, EigenbodyError, Frame, write_capture
from carve import CarveParams, VoxelGrid, carve_frame
from eigenbody.cli import main
from eigenbody.commands import carve as carve_command


@pytest.fixture(scope="module")
def tiny_capture(tmp_path_factory, scene_tools):
    rig = scene_tools.ring_rig(4, radius=2.5, heights=(-0.8, 1.0), f=110.0, size=(96, 72))
    frames = []
    for f, dx in enumerate((0.0, 0.15)):
        ell = [((dx + c[0], c[1], c[2]), ax) for c, ax in scene_tools.MANNEQUIN]
        frames.append(Frame(f"{f:06d}", {c.name: scene_tools.ellipsoid_silhouette(c, ell) for c in rig}))
    empty = {c.name: np.zeros((72, 96), bool) for c in rig}
    empty["cam00"] = frames[0].silhouettes["cam00"]
    frames.append(Frame("000002", empty))
    cap = Capture.from_frames(rig, frames, {"provenance": "carve test"})
    path = tmp_path_factory.mktemp("cap") / "cap"
    write_capture(path, cap)
    return path, cap


def test_cli_writes_grids_meshes_and_figures(tiny_capture, tmp_path, capsys):
    path, cap = tiny_capture
    before = sorted(p.relative_to(path) for p in path.rglob("*"))
    out = tmp_path / "out"
    rc = main(["carve", str(path), "--voxel-size", "0.04", "--frames", "0:2", "--out", str(out),
               "--pictures", "1"])
    assert rc == 0
    assert "carved 2/2" in capsys.readouterr().out
    assert sorted(p.relative_to(path) for p in path.rglob("*")) == before  # input untouched
    figs = json.loads((out / "figures.json").read_text())
    assert figs["n_frames"] == 2 and figs["n_ok"] == 2
    assert figs["params"]["voxel_size_m"] == 0.04
    assert figs["params"]["tolerance"] == CarveParams().tolerance
    ref = carve_frame(cap.rig, cap.frame(0).silhouettes, CarveParams(voxel_size_m=0.04))
    f0 = figs["frames"][0]
    assert f0["frame"] == "000000" and f0["ok"] and f0["n_voxels"] == ref.n_voxels > 100
    assert set(f0["reprojection_iou"]) == set(cap.rig.names)
    assert f0["volume_m3"] == pytest.approx(ref.volume_m3)
    grid = VoxelGrid.from_npz(out / "000000" / "grid.npz")
    np.testing.assert_array_equal(grid.occupancy, ref.grid.occupancy)
    assert trimesh.load(out / "000000" / "mesh.ply").is_watertight
    assert len(trimesh.load(out / "000000" / "points.ply").vertices) == ref.n_voxels
    assert (out / "000000" / "carve.png").stat().st_size > 1000
    assert not (out / "000001" / "carve.png").exists()
    assert not list(tmp_path.glob(".out.tmp-*"))


def test_cli_reports_an_empty_frame_and_bad_options(tiny_capture, tmp_path, capsys):
    path, _ = tiny_capture
    out = tmp_path / "out"
    rc = main(["carve", str(path), "--frames", "000002", "--out", str(out), "--no-progress",
               "--mesh-format", "obj"])
    assert rc == 1
    text = capsys.readouterr().out
    assert "carved 0/1" in text and "cam01" in text
    figs = json.loads((out / "figures.json").read_text())
    assert not figs["frames"][0]["ok"] and "cam01" in figs["frames"][0]["message"]
    assert (out / "000002" / "mesh.obj").exists()
    # bad parameters are one-line errors with exit status 2, nothing written
    assert main(["carve", str(path), "--voxel-size", "-1", "--out", str(tmp_path / "o3")]) == 2
    assert "voxel_size_m" in capsys.readouterr().err
    # an existing output is refused, a bad frame is named (the command module on its own)
    parser = argparse.ArgumentParser()
    carve_command.add_arguments(parser)
    with pytest.raises(EigenbodyError, match="not empty"):
        carve_command.run(parser.parse_args([str(path), "--out", str(out), "--no-progress"]))
    with pytest.raises(EigenbodyError, match="--frames: 'zz'"):
        carve_command.run(parser.parse_args([str(path), "--frames", "zz", "--out", str(tmp_path / "o2")]))
    assert not (tmp_path / "o2").exists() and not (tmp_path / "o3").exists()
    assert carve_command.select_frames(("a", "b", "c"), ["1:", "a", "-1"]) == ["b", "c", "a"]
