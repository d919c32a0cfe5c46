"""Departure Q (``spread_trim_*``): a leg widened in eigenspace by a hand resting on its thigh.

In ``bow`` of subject 3 (exact voxels, 2 cm) both leg chains are pure legs (0.97) but their spread
(0.0107) fails ``max_chain_spread`` (0.006): with the whole chain rejected (``spread_trim_min_fraction``
= 0, departure C alone) no leg chain is kept and the legs end up in the trunk's remainder (4 segments).
Their part from the foot passes, which certifies them: by default both legs are kept (6 segments).
"""

from __future__ import annotations

import numpy as np

from segment import SegmentParams

OFF = SegmentParams(spread_trim_min_fraction=0.0)
PREFIX = SegmentParams(spread_trim_keep_chain=False)


def _legs(seg, lab):
    out = []
    for s in seg.segments:
        c = np.bincount(lab[s.nodes], minlength=7)
        if int(np.argmax(c)) in (5, 6):
            out.append((int(np.argmax(c)), c.max() / c.sum(), s.nodes.size))
    return out


def _trims(seg):
    return [r for c in seg.info["chains"] for r in c["stops"] if r.startswith("spread above")]


def test_bow_leg_chains_kept_whole(shapes):
    _, _, lab = shapes.synth_body("bow", 0.02, 3)
    seg = shapes.segment_body("bow", 0.02, 3)
    assert seg.ok
    legs = _legs(seg, lab)
    assert sorted(k for k, _, _ in legs) == [5, 6], legs
    assert all(p >= 0.95 and n >= 500 for _, p, n in legs), legs
    assert len(seg.segments) == 6
    assert len(_trims(seg)) == 2 and all("whole chain" in r for r in _trims(seg))


def test_bow_leg_prefixes(shapes):
    _, _, lab = shapes.synth_body("bow", 0.02, 3)
    seg = shapes.segment_body("bow", 0.02, 3, params=PREFIX)
    legs = _legs(seg, lab)
    assert sorted(k for k, _, _ in legs) == [5, 6], legs
    assert all(p >= 0.99 and 200 <= n < 500 for _, p, n in legs), legs  # the shanks, without the thighs


def test_bow_without_the_trim_loses_the_legs(shapes):
    # departure C alone: a chain over max_chain_spread is rejected whole
    _, _, lab = shapes.synth_body("bow", 0.02, 3)
    seg = shapes.segment_body("bow", 0.02, 3, params=OFF)
    assert not _trims(seg)
    assert not any(n >= 200 for _, _, n in _legs(seg, lab))
