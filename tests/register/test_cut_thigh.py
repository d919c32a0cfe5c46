"""A leg chain cut back by departure Z (``SegmentParams.runon_cut``) keeps a thigh top centred on the thigh's axis.

Z cuts a chain that ran on into a thicker part. The cut plane is taken across the limb's own axis (the bins
before the widening), not across the chain's direction at the widening (which points where it ran on), and
the chain keeps past that plane only its nodes within ``SegmentParams.runon_tube_radii`` radii of the axis: the
skeleton curve's end then stays on the thigh's axis, which register's hip rules and junction refinement read
(docs/segment.md, Z).
"""

import numpy as np
import pytest
import scipy.sparse as sp

from segment import SegmentParams, build_graph
from segment._run_on import cut_run_on_chains

ON = SegmentParams(runon_cut=True)


def _grid(lo, hi):
    g = np.stack(np.meshgrid(*[np.arange(a, b + 1) for a, b in zip(lo, hi, strict=True)], indexing="ij"), -1)
    return g.reshape(-1, 3)


def _tube_run_on_slanted(direction):
    """A tube (radius 3 nodes, along +z) into a thick block (z 41-60, 6.6 x the tube's section) that it goes on
    into up to z 48 (the thigh's top beside the pelvis); the chain holds the tube and a strip of radius 3 from
    (0, 0, 38) on along ``direction`` through the block (a leg chain grown on past the crotch, up the side of
    the pelvis). Site values follow the chain. Returns (idx, segid, site)."""
    g = _grid((-12, -12, 0), (16, 12, 60))
    d = np.asarray(direction, np.float64)
    d /= np.linalg.norm(d)
    start = np.array([0.0, 0.0, 38.0])
    tube = (np.hypot(g[:, 0], g[:, 1]) <= 3.0) & (g[:, 2] <= 48)
    block = (g[:, 2] >= 41) & (np.abs(g[:, 0]) <= 8 + 4 * np.sign(d[0]) * (g[:, 0] * d[0] > 0)) \
        & (np.abs(g[:, 1]) <= 5 + 4 * (g[:, 1] * d[1] > 0))
    keep = tube | block
    idx = g[keep].astype(np.int64)
    x = idx.astype(np.float64)
    s = (x - start) @ d
    strip = (s >= 0) & (np.linalg.norm(x - start - np.outer(s, d), axis=1) <= 3.0) & (x[:, 2] >= 38)
    in_tube = tube[keep]
    chain = in_tube | strip
    # the run-on strip's site goes on from the tube's: its nodes above the tube's top follow the strip
    site = np.where(strip & (x[:, 2] > 48), 48.0 + s - (48.0 - 38.0) / d[2], np.where(chain, x[:, 2], np.nan))
    segid = np.where(chain, 0, -1).astype(np.int64)
    return idx, segid, site


@pytest.mark.parametrize("direction", [(0.4, 0.0, 0.9), (-0.3, 0.25, 0.9)])
def test_a_slanted_run_on_is_cut_across_the_limb_not_across_the_run(direction):
    idx, segid, site = _tube_run_on_slanted(direction)
    before = segid.copy()
    w = sp.csr_matrix(build_graph(idx, 26))
    out = cut_run_on_chains(idx, w, segid, site, [1], 1, ON)
    assert len(out) == 1 and out[0][0] == 0, out
    kept = segid == 0
    x = idx.astype(np.float64)
    # the tube below its end is kept whole
    assert np.all(kept[(before == 0) & (x[:, 2] <= 34)])
    # the kept top is centred on the tube's axis: across the axis, the chain keeps the same height on both
    # sides of it (a plane across the run's direction keeps one side several nodes higher than the other)
    top = kept & (x[:, 2] >= 30)
    centre = x[top, :2].mean(axis=0)
    assert np.linalg.norm(centre) <= 0.5, centre
    d = np.asarray(direction[:2], np.float64)
    d /= np.linalg.norm(d)
    side = x[:, :2] @ d
    hi_run = x[kept & (side >= 2) & (np.hypot(x[:, 0], x[:, 1]) <= 3), 2].max()
    hi_away = x[kept & (side <= -2) & (np.hypot(x[:, 0], x[:, 1]) <= 3), 2].max()
    assert abs(hi_run - hi_away) <= 1, (hi_run, hi_away)
    # nothing the chain keeps lies farther from the tube's axis than runon_tube_radii tube radii (plus a node)
    r_tube = np.sqrt(np.count_nonzero((before == 0) & (x[:, 2] == 20)) / np.pi)
    assert np.hypot(x[kept, 0], x[kept, 1]).max() <= SegmentParams().runon_tube_radii * r_tube + 1.0
    # what is given back is free, and it is the run-on strip's far part
    given = (before == 0) & ~kept
    assert np.all(np.isnan(site[given])) and np.all(segid[given] == -1)
    assert given.sum() >= 0.6 * np.count_nonzero((before == 0) & (x[:, 2] > 41))


def test_carved_t_pose_cut_leg_curve_ends_on_its_thigh_axis():
    # the standard suite's clean t_pose s2 (random subject 2, eight cameras, its seed's heading), carved at the
    # suite's grid phase: Z cuts the left leg (it ran on past the crotch). Cut across the chain's own direction,
    # the curve's proximal end lay 24 mm off the true hip-knee line and the hip 32 mm from the truth (19 mm with
    # Z off); cut across the thigh's axis: 9 mm and 22 mm
    pytest.importorskip("pyrender", reason="the carve needs synth's renders (pyrender on OSMesa)")
    import synth
    from eigenbody.config import apply_overrides
    from eigenbody.evaluation import _synth_case, load_suite, suite_config
    from eigenbody.pipeline import run_frame

    suite = load_suite("standard")
    case = next(c for c in suite.cases if c.case_id == "clean-t_pose-s2")
    cap, _ = _synth_case(case)
    cfg = apply_overrides(suite_config(suite), {"segment": {"runon_cut": True}}, "test_cut_thigh")
    frame = cap.frame(0)
    res = run_frame(cap.rig, frame, cfg)
    assert res.ok, res.message
    cut = res.segmentation.info["runon_cut"]
    assert cut, "Z cut no chain: the case no longer tests the cut"
    truth = synth.body_from_truth(frame.truth).joints_world
    reg = res.registration
    off_axis = {}
    for side in ("left", "right"):
        hip, knee = truth[f"{side}_hip"], truth[f"{side}_knee"]
        axis = (knee - hip) / np.linalg.norm(knee - hip)
        r = np.asarray(reg.skeleton_world[f"{side}_leg"][0]) - hip
        off_axis[side] = float(np.linalg.norm(r - (r @ axis) * axis))
    assert max(off_axis.values()) <= 0.015, off_axis
    hip_err = np.linalg.norm(np.asarray(reg.joints_world["left_hip"]) - truth["left_hip"])
    assert hip_err <= 0.027, hip_err
