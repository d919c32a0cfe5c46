"""``CarveParams.best_of_phases``: the carve grids at sub-voxel phases (carve/_phases.py)."""

import numpy as np
import pytest

from capture import EigenbodyError
from carve import CarveParams, carve_frame, grid_phase_bounds, grid_phase_params, grid_phase_shift_m


def test_default_is_one_grid_and_bad_values_are_refused():
    assert CarveParams().best_of_phases == 1
    for bad in (0, -2, 1.5, True, "4"):
        with pytest.raises(EigenbodyError, match="best_of_phases"):
            CarveParams(best_of_phases=bad)


def test_phase_j_grows_the_box_by_j_over_n_of_a_voxel():
    p = CarveParams(voxel_size_m=0.02, margin_m=0.05, best_of_phases=4)
    assert [grid_phase_shift_m(p, j) for j in range(4)] == pytest.approx([0.0, 0.005, 0.01, 0.015])
    q = grid_phase_params(p, 3)
    assert q.margin_m == pytest.approx(0.065) and q.best_of_phases == 1
    assert grid_phase_params(p, 0) == CarveParams(voxel_size_m=0.02, margin_m=0.05)
    lo, hi = grid_phase_bounds((np.zeros(3), np.ones(3)), p, 2)
    assert lo == pytest.approx([-0.01] * 3) and hi == pytest.approx([1.01] * 3)
    assert grid_phase_bounds(None, p, 2) is None
    for bad in (-1, 4, 1.0):
        with pytest.raises(EigenbodyError, match="grid phase"):
            grid_phase_shift_m(p, bad)


def test_the_phases_move_every_voxel_centre_by_a_fraction_of_a_voxel(scene_tools):
    """An ellipsoid carved at the four phases: origins step by s/4 along every axis; the hulls differ."""
    rig = scene_tools.ring_rig()
    body = [((0.0, 0.0, 0.0), (0.3, 0.2, 0.4))]
    sil = {c.name: scene_tools.ellipsoid_silhouette(c, body) for c in rig}
    p = CarveParams(voxel_size_m=0.04, best_of_phases=4)
    grids = [carve_frame(rig, sil, grid_phase_params(p, j)).grid for j in range(4)]
    for j in range(1, 4):
        step = (grids[0].origin_m - grids[j].origin_m) / p.voxel_size_m
        # the low corner moves down by j/4 of a voxel (modulo whole voxels of the box)
        frac = np.mod(step, 1.0)
        assert frac == pytest.approx([j / 4] * 3, abs=1e-9)
    counts = [g.count for g in grids]
    assert len(set(counts)) > 1
    # the same body: volumes agree to a few per cent
    vols = np.array([g.volume_m3 for g in grids])
    assert vols.max() / vols.min() < 1.15
