"""Stature estimate (register._register.volume_stature and the per-candidate fit).

The stature scales every prior (length and thickness ratios), the fill and
junction distances and the joints, so it must not follow the chains when they
stop short of the junctions or when a candidate assigns them wrongly.
"""

from dataclasses import replace

import numpy as np
import pytest

import carve
import register
import segment
import synth

OPEN_POSES = sorted(p for p, c in synth.POSE_CLASS.items() if c == "open")


@pytest.mark.slow
@pytest.mark.parametrize("subject,voxel_m", [("default", 0.03), ("random1", 0.03), ("random3", 0.02)],
                         ids=["default", "random1", "random3-child"])
def test_stature_within_ten_percent_through_segment(subject, voxel_m):
    """Every open pose, segment's own output: within 10 % of synth's stature.

    random_subject(3) is a 1.07 m child (shorter limbs for its height), voxelized at 2 cm;
    the stature the chain lengths alone imply is kept in ``info["joint_scale_m"]``.
    """
    subj = synth.default_subject() if subject == "default" else synth.random_subject(
        int(subject[-1]), "any")
    bad = []
    for pose in OPEN_POSES:
        body = synth.pose_body(subj, pose, (0.0, 0.0, 0.0), 35.0)
        origin, occ, _lab = synth.voxelize_body(body, voxel_m)
        seg = segment.segment_grid(carve.VoxelGrid(origin, voxel_m, occ))
        reg = register.register(seg)
        assert reg.ok, (pose, reg.message)
        ratio = reg.stature_m / subj.stature_m
        if not 0.9 <= ratio <= 1.1:
            bad.append((pose, round(ratio, 3), round(reg.info["joint_scale_m"] / subj.stature_m, 3)))
    assert not bad, f"stature / truth outside [0.9, 1.1] (pose, ratio, chain-only ratio): {bad}"


def _shortened(seg, factor):
    """The same segmentation with every chain's length scaled (chains stopping short)."""
    segs = []
    for s in seg.segments:
        c = np.asarray(s.curve_world)
        mid = c.mean(axis=0)
        c2 = mid + factor * (c - mid)
        segs.append(replace(s, curve_world=c2, length_m=factor * s.length_m,
                            ends_world=np.stack([c2[0], c2[-1]])))
    return replace(seg, segments=tuple(segs))


def test_stature_does_not_shrink_with_short_chains(make_seg, human):
    seg, _truth, _pieces = make_seg(human("T"), link_m=0.4)
    full = register.register(seg)
    short = register.register(_shortened(seg, 0.7))
    chains_only = register.register(_shortened(seg, 0.7), params=register.RegisterParams(
        stature_volume_sigma=0.0))
    assert full.ok and short.ok and chains_only.ok
    # the chain-length fit alone follows the chains down by ~30 %; with the volume it stays
    assert chains_only.stature_m < 0.8 * full.stature_m
    assert abs(short.stature_m / full.stature_m - 1) < 0.12, (short.stature_m, full.stature_m)
    assert short.info["joint_scale_m"] < 0.8 * full.info["joint_scale_m"]


def test_volume_stature_is_scale_free(make_seg, human):
    """A body scaled by k (voxels scaled too) gets k times the stature."""
    regs = []
    for k in (1.0, 0.6):
        seg, _truth, _pieces = make_seg(human("T", stature=1.75 * k), voxel_m=0.03 * k, link_m=0.4 * k,
                                        scale_m=0.2 * k)
        regs.append(register.register(seg))
    assert all(r.ok for r in regs)
    assert abs(regs[1].stature_m / regs[0].stature_m - 0.6) < 0.02
    assert abs(regs[1].info["stature_volume_m"] / regs[0].info["stature_volume_m"] - 0.6) < 0.01


def test_volume_stature_independent_of_assignment(make_seg, human):
    from register._register import volume_stature

    seg, _truth, _pieces = make_seg(human("T"), link_m=0.4)
    log_s, w = volume_stature(seg, register.default_body_model(), register.RegisterParams())
    assert w == pytest.approx(1 / 0.08 ** 2)
    reg = register.register(seg)
    assert reg.info["stature_volume_m"] == pytest.approx(np.exp(log_s))
    # every candidate's stature lies between the volume's and its chains' fit
    for c in reg.candidates:
        lo, hi = sorted((np.exp(log_s), c.terms["chain_scale_m"]))
        assert lo - 1e-9 <= c.terms["stature_m"] <= hi + 1e-9
    off = volume_stature(seg, register.default_body_model(), register.RegisterParams(stature_volume_sigma=0))
    assert off == (0.0, 0.0)
    text = register.format_report(reg)
    assert f"stature estimate: {reg.stature_m:.3f} m (volume {np.exp(log_s):.3f} m, chain lengths" in text
