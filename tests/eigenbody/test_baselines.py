"""Baseline partitions on a voxel stick figure built by hand."""

import numpy as np

import segment
from eigenbody.baselines import BaselineParams, geodesic_partition, kmeans_partition

VOXEL_M = 0.02


def _capsule(P, a, b, r):
    a, b = np.asarray(a, float), np.asarray(b, float)
    ab = b - a
    t = np.clip((P - a) @ ab / (ab @ ab), 0.0, 1.0)
    return np.linalg.norm(P - (a + t[:, None] * ab), axis=1) < r


def _stick_figure():
    """A T-posed figure of capsules on a 2 cm lattice; returns indices, points, truth chain ids."""
    idx = np.mgrid[-45:46, -8:9, 0:90].reshape(3, -1).T
    P = idx * VOXEL_M
    parts = [
        ([0, 0, 0.95], [0, 0, 1.42], 0.13),   # trunk
        ([0, 0, 1.52], [0, 0, 1.72], 0.08),   # head (joined by the neck below)
        ([0.16, 0, 1.40], [0.85, 0, 1.40], 0.05),   # arm
        ([-0.16, 0, 1.40], [-0.85, 0, 1.40], 0.05),  # arm
        ([0.1, 0, 0.9], [0.1, 0, 0.05], 0.06),  # leg
        ([-0.1, 0, 0.9], [-0.1, 0, 0.05], 0.06),  # leg
    ]
    masks = [_capsule(P, *p) for p in parts]
    neck = _capsule(P, [0, 0, 1.40], [0, 0, 1.55], 0.05)
    occ = np.any(masks, axis=0) | neck
    truth = np.full(len(P), -1)
    for i in reversed(range(len(parts))):
        truth[masks[i]] = i
    truth[neck & (truth < 0)] = 1
    return idx[occ], P[occ], truth[occ]


def test_geodesic_partition_of_an_open_figure_gives_its_six_chains():
    idx, pts, truth = _stick_figure()
    W = segment.build_graph(idx, 26)
    seg, t = geodesic_partition(W, pts, BaselineParams())
    assert seg.shape == (len(pts),) and np.all(seg >= 0)
    assert len(np.unique(seg)) == 6
    # each truth limb (arms, legs, head) lies mostly in one segment of its own
    for part in (1, 2, 3, 4, 5):
        m = truth == part
        ids, counts = np.unique(seg[m], return_counts=True)
        best = ids[np.argmax(counts)]
        assert counts.max() / m.sum() > 0.8
        assert np.mean(truth[seg == best] == part) > 0.8
    # site values are geodesic distances from the top: they grow down the legs
    leg = seg == np.bincount(seg[truth == 4]).argmax()
    assert np.corrcoef(t[leg], -pts[leg, 2])[0, 1] > 0.95


def test_kmeans_partition_of_the_eigenmap():
    idx, pts, truth = _stick_figure()
    W = segment.build_graph(idx, 26)
    Y, _, _ = segment.laplacian_eigenmap(W, 6, segment.SegmentParams())
    seg, t = kmeans_partition(Y, BaselineParams())
    assert len(np.unique(seg)) == 6 and np.all(np.isfinite(t))
    # deterministic (seeded)
    seg2, _ = kmeans_partition(Y, BaselineParams())
    assert np.array_equal(seg, seg2)
