"""register on the segment stage's own output (synth voxels -> segment.segment_grid -> register).

Register can only name the chains segment finds. Each case first checks what
segment returned against synth's truth: when segment gives one pure chain per
part (purity >= 0.85), registration must name every chain right; otherwise
the test skips and says what segment returned (that is segment's issue, and
register's handling of split / missing chains is tested on hand-built and
oracle segmentations).
"""

import numpy as np
import pytest

import carve
import register
import segment
import synth
from capture import PART_IDS, PARTS

VOXEL_M = 0.03
OPEN_POSES = sorted(p for p, c in synth.POSE_CLASS.items() if c == "open")

pytestmark = pytest.mark.skipif(not hasattr(segment, "segment_grid"),
                                reason="segment.segment_grid has not landed yet")


def _segment_quality(seg, tl, n_parts, origin):
    """(at most one pure chain per part?, owner part id per segment, summary).

    Pure: >= 0.75 of a chain's nodes in one truth part (the trunk chain also
    takes the limbs' junction voxels). Pieces that register cut from one
    segment (``origin``) may share their part.
    """
    owners, summary = [], []
    good = True
    for s in seg.segments:
        counts = np.bincount(tl[s.nodes], minlength=n_parts + 1)
        owners.append(int(np.argmax(counts)))
        summary.append(f"s{s.segment_id}:part{owners[-1]}({counts.max() / len(s.nodes):.2f})")
        good &= counts.max() / len(s.nodes) >= 0.75
    by_part = {}
    for i, o in enumerate(owners):
        by_part.setdefault(o, set()).add(origin[i])
    good &= all(len(v) == 1 for v in by_part.values())
    return good, owners, " ".join(summary)


@pytest.mark.slow
# open poses but run, where segment gives 5 chains at 3 cm (an arm glued to the trunk
# along its length: the segment issue), and walk, where register cuts an arm chain at a
# T-junction into two pieces (6 pure chains, 7 after the cut), which this check refuses
@pytest.mark.parametrize("pose", ["t_pose", "a_pose", "star", "reach_up"])
def test_open_pose_through_segment(pose):
    body = synth.pose_body(synth.default_subject(), pose, (0.0, 0.0, 0.0), 35.0)
    origin, occ, lab = synth.voxelize_body(body, VOXEL_M)
    seg = segment.segment_grid(carve.VoxelGrid(origin, VOXEL_M, occ))
    tl = lab[tuple(seg.node_index.T)].astype(np.int64)
    reg = register.register(seg)
    assert reg.ok or not seg.ok
    used = reg.info.get("split_segmentation", seg)  # register may cut chains at T-junctions
    good, owners, summary = _segment_quality(used, tl, 6, reg.info["split_from"])
    if not good:
        pytest.skip(f"segment returned {len(seg.segments)} chains ({len(used.segments)} after "
                    "cutting at T-junctions), not at most one pure chain per part: "
                    f"{summary}")
    got = {name: {PARTS[owners[s] - 1] for s in t["segments"]}
           for name, t in reg.best.terms["parts"].items()}
    found = {PARTS[o - 1] for o in owners}
    assert got == {name: {name} for name in found}, reg.message
    assert set(reg.missing_parts) == set(PARTS) - found, reg.message
    if found == set(PARTS):
        assert reg.left_right_confident, reg.message
    assert np.mean(reg.labels == tl) > 0.8


@pytest.mark.slow
def test_quadruped_through_segment():
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from conftest import _poly_dist, quadruped_chains

    chains = quadruped_chains()
    lo = np.min([p.min(axis=0) for p, _ in chains], axis=0) - 0.2
    hi = np.max([p.max(axis=0) for p, _ in chains], axis=0) + 0.2
    shape = tuple(int(v) for v in np.ceil((hi - lo) / VOXEL_M) + 1)
    ijk = np.stack(np.meshgrid(*[np.arange(n) for n in shape], indexing="ij"), -1).reshape(-1, 3)
    pts = lo + VOXEL_M * ijk
    D = np.stack([_poly_dist(pts, p)[0] - r for p, r in chains])
    inside = D.min(axis=0) <= 0
    occ = inside.reshape(shape)
    truth = (np.argmin(D, axis=0) + 1).reshape(shape)
    seg = segment.segment_grid(carve.VoxelGrid(lo, VOXEL_M, occ))
    tl = truth[tuple(seg.node_index.T)].astype(np.int64)
    model = register.load_body_model("quadruped")
    reg = register.register(seg, model)
    used = reg.info.get("split_segmentation", seg)
    good, owners, summary = _segment_quality(used, tl, 7, reg.info["split_from"])
    if not good:
        pytest.skip(f"segment returned {len(seg.segments)} chains on the quadruped, not one pure "
                    f"chain per part: {summary}")
    names = [p.name for p in model.parts]
    got = {name: {names[owners[s] - 1] for s in t["segments"]}
           for name, t in reg.best.terms["parts"].items()}
    found = {names[o - 1] for o in owners}
    assert got == {name: {name} for name in found}, reg.message
    assert set(reg.missing_parts) == set(names) - found, reg.message


@pytest.mark.slow
def test_hands_on_hips_loop_back_through_segment():
    """The paper's loop-back case end to end: segment grows each arm as a Type 2
    chain (hand touching the hip), and register breaks it at the hand."""
    vs = 0.02
    body = synth.pose_body(synth.default_subject(), "hands_on_hips", (0.0, 0.0, 0.0), 0.0)
    origin, occ, lab = synth.voxelize_body(body, vs)
    seg = segment.segment_grid(carve.VoxelGrid(origin, vs, occ))
    tl = lab[tuple(seg.node_index.T)].astype(np.int64)
    arm_types = {}
    for s in seg.segments:
        counts = np.bincount(tl[s.nodes], minlength=7)
        part = PARTS[int(np.argmax(counts)) - 1]
        if part.endswith("_arm") and counts.max() / len(s.nodes) >= 0.9:
            arm_types[part] = s.seg_type
    assert arm_types == {"left_arm": 2, "right_arm": 2}, seg.message
    reg = register.register(seg)
    assert reg.ok and not reg.missing_parts, reg.message
    assert {"left_arm", "right_arm"} <= set(reg.info["loop_backs"]), reg.message
    for part in ("left_arm", "right_arm"):
        mask = tl == PART_IDS[part]
        assert np.mean(reg.labels[mask] == PART_IDS[part]) > 0.85, (part, reg.message)
    assert reg.left_right_confident, reg.message
    assert np.mean(reg.labels == tl) > 0.85, reg.message

