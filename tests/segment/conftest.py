"""Shapes for the segment tests, built by construction.

Bodies come from ``synth`` (posed mannequins voxelised with exact part labels);
the 2-D example is drawn here (the paper's Fig. 2: parts of different
thickness and a loop-back).
"""

from __future__ import annotations

import functools

import numpy as np
import pytest


@functools.cache
def synth_body(pose: str, voxel_size_m: float = 0.02, subject: int | None = None,
               position_m: tuple = (0.0, 0.0, 0.0)):
    """(node_index (n,3) int64, points_world (n,3), labels (n,) uint8) of a voxelised synth body.

    ``position_m`` (metres) moves the body on ``synth.voxelize_body``'s lattice, which is aligned with multiples of
    the voxel size: at the origin the lattice is mirror-symmetric about the body's sagittal plane."""
    import synth

    sub = synth.default_subject() if subject is None else synth.random_subject(subject)
    body = synth.pose_body(sub, pose, position_m=tuple(position_m))
    origin, occ, lab = synth.voxelize_body(body, voxel_size_m)
    idx = np.argwhere(occ).astype(np.int64)
    return idx, origin + voxel_size_m * idx, lab[occ]


@functools.cache
def segment_body(pose: str, voxel_size_m: float = 0.02, subject: int | None = None, params=None,
                 position_m: tuple = (0.0, 0.0, 0.0)):
    """``segment.segment_nodes`` of :func:`synth_body` (cached: several tests segment the same body with the
    same parameters; the returned Segmentation must not be modified)."""
    from segment import segment_nodes

    idx, pts, _ = synth_body(pose, voxel_size_m, subject, tuple(position_m))
    return segment_nodes(idx, pts, params)


def paper_2d_example():
    """Pixels of a 2-D figure like the paper's Fig. 2.

    A thick trunk, two arms (thin and medium), a thick leg and a loop-back
    arc whose both ends join the trunk.

    Returns
    -------
    node_index : (n, 2) int64
        (column, row) of each pixel.
    labels : (n,) uint8
        1 trunk, 2 thin arm, 3 medium arm, 4 leg, 5 loop-back.
    """
    H = W = 140
    yy, xx = np.mgrid[0:H, 0:W]
    P = np.stack([xx, yy], -1).astype(float)
    lab = np.zeros((H, W), np.uint8)

    def capsule(a, b, r, label):
        a, b = np.asarray(a, float), np.asarray(b, float)
        ab = b - a
        t = np.clip(((P - a) @ ab) / (ab @ ab), 0, 1)
        d = np.linalg.norm(P - (a + t[..., None] * ab), axis=-1)
        lab[(d <= r) & (lab == 0)] = label

    capsule((70, 30), (70, 100), 9, 1)
    capsule((78, 40), (125, 15), 2.0, 2)
    capsule((62, 40), (15, 15), 3.5, 3)
    capsule((70, 100), (70, 135), 5.0, 4)
    for a in np.linspace(-np.pi / 2, np.pi / 2, 200):
        c = np.array([79 + 28 * np.cos(a), 75 + 18 * np.sin(a)])
        lab[(np.linalg.norm(P - c, axis=-1) <= 3.0) & (lab == 0)] = 5
    idx = np.argwhere(lab > 0)[:, ::-1].astype(np.int64)
    return idx, lab[idx[:, 1], idx[:, 0]]


def purity_table(seg, labels):
    """(segment id, size, majority label, purity) for every segment."""
    out = []
    for s in seg.segments:
        counts = np.bincount(labels[s.nodes], minlength=int(labels.max()) + 1)
        out.append((s.segment_id, s.nodes.size, int(np.argmax(counts)), counts.max() / counts.sum()))
    return out


def part_purities(seg, labels):
    """(majority truth label, purity, size) for every segment, in segment order."""
    return [(lab, purity, size) for _, size, lab, purity in purity_table(seg, labels)]


def chains_by_label(seg, labels):
    """{majority truth label: (chain size, purity)} for every segment (where one chain per label is expected;
    a later segment with the same majority label replaces an earlier one)."""
    out = {}
    for s in seg.segments:
        c = np.bincount(labels[s.nodes], minlength=int(labels.max()) + 1)
        out[int(np.argmax(c))] = (s.nodes.size, c.max() / c.sum())
    return out


class _Shapes:
    synth_body = staticmethod(synth_body)
    segment_body = staticmethod(segment_body)
    paper_2d_example = staticmethod(paper_2d_example)
    purity_table = staticmethod(purity_table)
    chains_by_label = staticmethod(chains_by_label)
    part_purities = staticmethod(part_purities)


@pytest.fixture(scope="session")
def shapes():
    """The shape builders above (test modules cannot import conftest under importlib mode)."""
    return _Shapes


@pytest.fixture
def rng():
    return np.random.default_rng(0)
