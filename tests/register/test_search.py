"""The candidate search (branch and bound) and segments that are not parts.

The bound must not change the answer: the best candidate with the default
pruning equals the best of an exhaustive search. Segments that play no part
are left out, absorbed into the part they touch when small, and reported.
"""

import numpy as np
import pytest

import register
from capture import PART_IDS, PARTS

# no heuristic part of the bound (prior terms not counted), every candidate within the margin
# listed; the contact, future-option and leftover terms of the bound are exact or admissible
EXHAUSTIVE = dict(max_candidates=10**6, prune_part_slack=1e3, max_search_nodes=10**7)
# no pruning at all (every candidate within 300 decades)
NO_PRUNING = dict(EXHAUSTIVE, prune_log10_ratio=300.0)
STUB = (np.array([[0.14, 0.0, 1.15], [0.26, 0.02, 1.12]]), 0.035)  # a 12 cm bump on the trunk's side
POLE = (np.array([[0.8, 0.6, 0.3], [0.8, 0.6, 0.75]]), 0.04)      # a separate 45 cm pole


def _parts(reg, pieces):
    orig = reg.info["split_from"]
    return {n: {pieces[orig[s]][0] for s in t["segments"]} for n, t in reg.best.terms["parts"].items()}


def _busy(make_seg, human, pose="T"):
    """Both arms and a leg cut in two, an extra stub and extra weak links: 10 segments."""
    return make_seg(human(pose) + [STUB], link_m=0.35, split={2: 0.45, 3: 0.55, 4: 0.5})


@pytest.mark.parametrize("pose", ["T", "A", "hips"])
def test_bound_keeps_the_exhaustive_best(make_seg, human, pose):
    seg, _truth, _pieces = _busy(make_seg, human, pose)
    assert len(seg.segments) == 10
    fast = register.register(seg)
    full = register.register(seg, params=register.RegisterParams(**EXHAUSTIVE))
    assert not fast.info["truncated"] and not full.info["truncated"]
    assert fast.best.assignment == full.best.assignment
    assert fast.best.terms["log10_p"] == pytest.approx(full.best.terms["log10_p"])
    # the listed runners-up within 5 decades of the best (P > 1e-5 after normalising) are the
    # exhaustive search's, in order; farther back the prior-term heuristic of the bound
    # (prune_part_slack) may cut some (the "hips" frame, merge_max_turn_deg on: a trunk chain
    # through the stub 6.1 decades behind)
    top = fast.best.terms["log10_p"] - 5.0
    near = [c.terms["log10_p"] for c in fast.candidates if c.terms["log10_p"] >= top]
    assert len(near) > 5
    assert near == pytest.approx([c.terms["log10_p"] for c in full.candidates[:len(near)]])
    assert fast.info["search_nodes"] < full.info["search_nodes"] / 3


def test_bound_keeps_the_unpruned_best(make_seg, human):
    seg, _truth, _pieces = make_seg(human("T") + [STUB], link_m=0.35, split={2: 0.45})
    fast = register.register(seg)
    full = register.register(seg, params=register.RegisterParams(**NO_PRUNING))
    assert fast.best.assignment == full.best.assignment
    assert fast.best.terms["log10_p"] == pytest.approx(full.best.terms["log10_p"])
    assert len(full.candidates) > 10 * len(fast.candidates)


def test_busy_frame_registers_right(make_seg, human):
    seg, _truth, pieces = _busy(make_seg, human)
    reg = register.register(seg)
    assert _parts(reg, pieces) == {name: {i} for i, name in enumerate(PARTS)}, reg.message
    assert "search truncated" not in reg.message
    assert len(reg.candidates) <= register.RegisterParams().max_candidates


def test_truncation_is_reported(make_seg, human):
    seg, _truth, _pieces = _busy(make_seg, human)
    reg = register.register(seg, params=register.RegisterParams(max_search_nodes=40))
    assert reg.info["truncated"] and "search truncated" in reg.message
    assert reg.info["search_nodes"] <= 41
    assert "TRUNCATED at max_search_nodes" in register.format_report(reg)
    assert "; complete" in register.format_report(register.register(seg))


def test_small_extra_piece_is_left_out_and_absorbed(make_seg, human):
    seg, truth, pieces = make_seg(human("T") + [STUB], link_m=0.25)
    assert len(seg.segments) == 7
    reg = register.register(seg)
    assert _parts(reg, pieces) == {name: {i} for i, name in enumerate(PARTS)}, reg.message
    assert reg.missing_parts == ()
    assert list(reg.best.terms["leftover"]) == [6]
    assert "segments left out (no part): 6 (0." in reg.message and "absorbed into trunk" in reg.message
    # the stub's voxels took the label of the part they touch
    stub_nodes = seg.segments[6].nodes
    assert np.all(reg.labels[stub_nodes] == PART_IDS["trunk"])


def test_long_extra_piece_stays_unlabelled_and_is_said(make_seg, human):
    seg, truth, pieces = make_seg(human("T") + [POLE], link_m=0.25)
    reg = register.register(seg)
    assert _parts(reg, pieces) == {name: {i} for i, name in enumerate(PARTS)}, reg.message
    assert list(reg.best.terms["leftover"]) == [6]
    assert "6 (0.45 m, unlabelled)" in reg.message
    assert not reg.labels[truth == 6].any()  # reported, not guessed
    # the rest is labelled as usual
    ids = np.array([PART_IDS[p] for p in PARTS])
    body = truth < 6
    assert np.mean(reg.labels[body] == ids[truth[body]]) > 0.9


def test_missing_part_with_an_extra_piece(make_seg, human):
    """Fewer limbs than parts and one piece that is no part: the arm is missing, the stub left out."""
    seg, _truth, pieces = make_seg(human("T") + [STUB], link_m=0.25, drop=(3,))
    reg = register.register(seg)
    assert reg.ok
    assert len(reg.missing_parts) == 1 and reg.missing_parts[0].endswith("_arm")
    assert "missing parts: " + reg.missing_parts[0] in reg.message
    got = _parts(reg, pieces)
    assert got["trunk"] == {0} and got["head"] == {1} and {4, 5} == got["left_leg"] | got["right_leg"]
