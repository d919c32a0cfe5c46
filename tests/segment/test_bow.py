"""Departure Q (``spread_trim_min_fraction``): a leg widened in eigenspace by a hand on its thigh.

In ``bow`` of subject 3 (exact voxels, 2 cm) both leg chains are pure legs (0.97) but their spread
(0.0107) fails ``max_chain_spread`` (0.006), so without the trim no leg chain is kept and the legs
end up in the trunk's remainder (4 segments). With the trim each leg keeps its part from the foot.
"""

from __future__ import annotations

import numpy as np

from segment import SegmentParams

ON = SegmentParams(spread_trim_min_fraction=0.3)


def _legs(seg, lab):
    out = []
    for s in seg.segments:
        c = np.bincount(lab[s.nodes], minlength=7)
        if int(np.argmax(c)) in (5, 6):
            out.append((int(np.argmax(c)), c.max() / c.sum(), s.nodes.size))
    return out


def test_bow_legs_kept_with_spread_trim(shapes):
    _, _, lab = shapes.synth_body("bow", 0.02, 3)
    seg = shapes.segment_body("bow", 0.02, 3, params=ON)
    assert seg.ok
    legs = _legs(seg, lab)
    assert sorted(k for k, _, _ in legs) == [5, 6], legs
    assert all(p >= 0.95 and n >= 200 for _, p, n in legs), legs
    assert len(seg.segments) == 6
    trimmed = [c for c in seg.info["chains"] if any("kept the first" in r for r in c["stops"])]
    assert len(trimmed) == 2


def test_spread_trim_off_rejects_whole_chain(shapes):
    # the default keeps departure C as it was: a chain over max_chain_spread is never kept in part
    seg = shapes.segment_body("bow", 0.02, 3)
    assert SegmentParams().spread_trim_min_fraction == 0.0
    assert not any("kept the first" in r for c in seg.info["chains"] for r in c["stops"])
