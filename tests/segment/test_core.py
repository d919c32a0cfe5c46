"""The chains as grown (``Segmentation.core``) beside the junction re-decision (departures O and S)."""

import numpy as np

from segment import SegmentParams, segment_nodes

OS = SegmentParams(fork_chains=True, junction_solids=True)
NONE = SegmentParams(fork_chains=False, junction_solids=False)


def test_core_is_the_segmentation_without_the_re_decision(shapes):
    idx, pts, lab = shapes.synth_body("t_pose")
    plain = shapes.segment_body("t_pose", params=NONE)
    assert plain.core is None  # nothing re-decided
    seg = shapes.segment_body("t_pose")  # the defaults: O and S on
    assert seg.core is not None and seg.core.core is None
    core = seg.core
    # the chains as grown: exactly what the segmentation without O and S gives
    assert np.array_equal(core.segment_id, plain.segment_id)
    assert np.array_equal(core.site_t, plain.site_t, equal_nan=True)
    assert len(core.segments) == len(plain.segments)
    for a, b in zip(core.segments, plain.segments, strict=True):
        assert np.array_equal(a.nodes, b.nodes) and np.allclose(a.curve_world, b.curve_world)
        assert a.length_m == b.length_m and np.array_equal(a.thickness_m, b.thickness_m)
    assert [(c.a, c.b, c.probability) for c in core.end_graph.connections] == \
        [(c.a, c.b, c.probability) for c in plain.end_graph.connections]
    # the re-decision moved voxels (the thigh tops to the legs, the neck to the head: 244 nodes), and the
    # segments it touched were fitted again on their new nodes
    moved = seg.segment_id != core.segment_id
    assert seg.info["junction_nodes_moved"] == int(moved.sum()) > 100
    pure = {}
    for s in (core, seg):
        for sg in s.segments:
            c = np.bincount(lab[sg.nodes], minlength=7)
            pure.setdefault(int(np.argmax(c)), []).append(c.max() / c.sum())
    assert pure[1][1] > pure[1][0] + 0.04, pure  # trunk 0.910 -> 0.970
    assert all(after >= 0.95 for part, (_, after) in pure.items() if part != 1), pure
    touched = set(np.unique(seg.segment_id[moved])) | set(np.unique(core.segment_id[moved]))
    for a, b in zip(core.segments, seg.segments, strict=True):
        assert (a is b) == (a.segment_id not in touched)


def test_two_d_input_has_no_core(shapes):
    idx, _ = shapes.paper_2d_example()
    seg = segment_nodes(idx, idx.astype(float), OS)
    assert seg.ok and seg.core is None
