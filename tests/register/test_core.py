"""Register reads the chains as grown (``Segmentation.core``) when segment re-decided the junctions."""

import dataclasses

import numpy as np
import pytest

import synth
from capture import EigenbodyError
from register import register
from segment import SegmentParams, segment_nodes


def _voxels(pose):
    origin, occ, lab = synth.voxelize_body(synth.pose_body(synth.default_subject(), pose), 0.02)
    idx = np.argwhere(occ).astype(np.int64)
    return idx, origin + 0.02 * idx, lab[occ]


@pytest.mark.parametrize("pose", ["t_pose", "hands_on_hips"])
def test_registration_of_a_re_decided_segmentation_is_that_of_its_core(pose):
    idx, pts, lab = _voxels(pose)
    plain = segment_nodes(idx, pts, SegmentParams(fork_chains=False, junction_solids=False))
    refined = segment_nodes(idx, pts)  # the defaults: O and S on
    assert refined.core is not None and not np.array_equal(refined.segment_id, plain.segment_id)
    a, b = register(plain), register(refined)
    assert b.info["segmentation_core"] and "segmentation_core" not in a.info
    assert np.array_equal(a.labels, b.labels)
    assert a.joints_world.keys() == b.joints_world.keys()
    for k, v in a.joints_world.items():
        assert np.array_equal(v, b.joints_world[k]), k
    assert a.best.probability == b.best.probability and a.stature_m == b.stature_m
    # and the registration is the right one (its labels agree with the truth on most voxels)
    assert np.mean(b.labels == lab) > 0.85


def test_a_core_of_other_nodes_is_refused():
    idx, pts, _ = _voxels("t_pose")
    refined = segment_nodes(idx, pts, SegmentParams(fork_chains=True, junction_solids=True))
    other = segment_nodes(idx[:-50], pts[:-50])
    with pytest.raises(EigenbodyError, match="core"):
        register(dataclasses.replace(refined, core=other))
