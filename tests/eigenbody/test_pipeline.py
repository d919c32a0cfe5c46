"""Pipeline helpers on constructed grids."""

import numpy as np

from eigenbody.pipeline import prune_spurs


def test_prune_spurs_removes_a_one_voxel_whisker_and_keeps_the_body():
    occ = np.zeros((20, 20, 30), bool)
    occ[5:12, 5:12, 2:20] = True          # a solid block (the body)
    occ[8, 8, 20:28] = True               # a whisker 1 voxel thick standing on it
    occ[15, 15, 5] = True                 # a lone voxel
    out = prune_spurs(occ, 4)
    assert not out[8, 8, 21:28].any() and not out[15, 15, 5]
    assert out[5:12, 5:12, 2:20].sum() >= 0.97 * 7 * 7 * 18  # only corners/edges may go
    assert not (out & ~occ).any()  # never adds a voxel


def test_prune_spurs_disabled_and_on_empty_grids():
    occ = np.zeros((4, 4, 4), bool)
    occ[1, 1, 1] = True
    assert np.array_equal(prune_spurs(occ, 0), occ)
    assert not prune_spurs(np.zeros((3, 3, 3), bool), 4).any()
