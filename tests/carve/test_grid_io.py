import numpy as np
import pytest
import trimesh

from capture import EigenbodyError
from carve import VoxelGrid


def _ball_grid():
    n = 24
    ijk = np.indices((n, n, n)).reshape(3, -1).T
    occ = (np.linalg.norm(ijk - 11.5, axis=1) <= 9).reshape(n, n, n)
    return VoxelGrid(np.array([0.1, -0.2, 0.3]), 0.05, occ)


def test_npz_round_trip(tmp_path):
    g = _ball_grid()
    g.to_npz(tmp_path / "g.npz")
    back = VoxelGrid.from_npz(tmp_path / "g.npz")
    np.testing.assert_array_equal(back.occupancy, g.occupancy)
    np.testing.assert_array_equal(back.origin_m, g.origin_m)
    assert back.voxel_size_m == g.voxel_size_m and back.occupancy.dtype == bool


def test_npz_errors_name_the_file(tmp_path):
    with pytest.raises(EigenbodyError, match="not found"):
        VoxelGrid.from_npz(tmp_path / "missing.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(EigenbodyError, match="junk.npz"):
        VoxelGrid.from_npz(tmp_path / "junk.npz")
    np.savez(tmp_path / "other.npz", a=np.zeros(3))
    with pytest.raises(EigenbodyError, match="other.npz.*format"):
        VoxelGrid.from_npz(tmp_path / "other.npz")


def test_ply_point_cloud_is_valid(tmp_path):
    g = _ball_grid()
    g.write_ply_points(tmp_path / "p.ply")
    pc = trimesh.load(tmp_path / "p.ply")
    np.testing.assert_allclose(np.asarray(pc.vertices), g.occupied_centers())


@pytest.mark.parametrize("suffix", [".ply", ".obj"])
def test_mesh_is_closed_and_encloses_the_voxels(tmp_path, suffix):
    g = _ball_grid()
    g.write_mesh(tmp_path / f"m{suffix}")
    mesh = trimesh.load(tmp_path / f"m{suffix}", process=True)
    assert mesh.is_watertight
    assert mesh.volume > 0  # outward normals
    assert mesh.volume == pytest.approx(g.volume_m3, rel=0.1)
    lo, hi = g.bounds_m
    assert np.all(mesh.bounds[0] >= lo - 1e-9) and np.all(mesh.bounds[1] <= hi + 1e-9)
    assert np.linalg.norm(mesh.centroid - g.occupied_centers().mean(0)) < 0.01


def test_mesh_rejects_unknown_suffix_and_handles_empty(tmp_path):
    g = VoxelGrid(np.zeros(3), 0.1, np.zeros((3, 3, 3), bool))
    with pytest.raises(EigenbodyError, match=r"\.ply or \.obj"):
        g.write_mesh(tmp_path / "m.stl")
    v, f = g.surface_mesh()
    assert v.shape == (0, 3) and f.shape == (0, 3)
    g.write_mesh(tmp_path / "m.ply")
    g.write_ply_points(tmp_path / "p.ply")
    assert (tmp_path / "m.ply").stat().st_size > 0
