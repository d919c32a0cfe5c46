"""Contact poses: a hand held on the head (standard suite's hand_on_head, hands_clasped).

segment grows one Type 2 segment up the trunk, over the arm whose hand holds
the head, into the head; the other arm hangs at the side with its upper end
swallowed by the trunk, where segment (or register's T-junction cut) cut the
trunk. Three rules make the right registration win: the loop-back's free end
is cut a head length from the top (``free_end_cut_ratio``), the hanging arm
attaches at the join inside the trunk's chain (``interior_attach_factor``),
and the head has a volume-share prior (human.json).
"""

import json

import numpy as np

import register


def _parts(reg):
    return {name: sorted(t["segments"]) for name, t in reg.best.terms["parts"].items()}


def _hand_on_head(make_seg, human, cut=0.38):
    """Segments: 0, 1 the Type 2 trunk-and-head chain cut at ``cut`` of its length
    (1 runs from the shoulders into the head, free at its top); 2 the left arm
    hanging from the cut; 3, 4 the legs. The right arm is in segment 1 (no chain
    of its own)."""
    chains = human("T")
    loop = (np.array([[0, 0, 0.95], [0, 0, 1.45], [0.12, 0.05, 1.62], [0, 0, 1.80]]), 0.11)
    z = 0.95 + cut * 0.94  # the loop-back's curve is 0.94 m long
    arm = (np.array([[-0.20, 0, z], [-0.22, 0.02, z - 0.28], [-0.22, 0.04, z - 0.52]]), 0.04)
    seg, _truth, _pieces = make_seg([loop, arm] + chains[4:], link_m=0.25, split={0: cut},
                                    seg_types={0: 2, 1: 2, 2: 1, 3: 1, 4: 1})
    return seg


def test_hand_on_head_gives_the_head_the_top_of_the_loop_back(make_seg, human):
    seg = _hand_on_head(make_seg, human)
    wrong = {"trunk": [0], "head": [1], "left_arm": [2], "left_leg": [3], "right_leg": [4]}
    for off in (dict(free_end_cut_ratio=0.0), dict(free_end_cut_ratio=0.0, interior_attach_factor=0.0)):
        reg = register.register(seg, params=register.RegisterParams(**off))
        assert _parts(reg) == wrong, (off, reg.message)  # the head takes the upper trunk
    reg = register.register(seg, params=register.RegisterParams(interior_attach_factor=0.0))
    assert _parts(reg)["trunk"] == [0], reg.message  # cut, but the arm cannot attach below the top
    reg = register.register(seg)
    assert "cut 0.26 m from its free end 1: pieces 1, 5" in reg.message
    got = _parts(reg)
    assert got["trunk"] == [0, 1] and got["head"] == [5] and got["left_arm"] == [2], reg.message
    assert reg.missing_parts == ("right_arm",)
    # the arm attaches at the join inside the trunk's chain, at a discount
    p = register.RegisterParams()
    assert 0 < reg.best.terms["attach"]["left_arm"] <= p.interior_attach_factor


def test_a_head_is_not_a_third_of_the_body(make_seg, human):
    seg = _hand_on_head(make_seg, human)
    d = json.loads(register.builtin_model_path("human").read_text())
    head = next(p for p in d["parts"] if p["name"] == "head")
    assert head["volume"]["median_ratio"] < 0.1
    head.pop("volume")
    no_prior = register.body_model_from_dict(d, "no-head-volume")
    params = register.RegisterParams(interior_attach_factor=0.0)
    off = register.register(seg, no_prior, params)
    assert _parts(off)["head"] == [1, 5], off.message
    assert off.best.terms["parts"]["head"]["volume_share"] > 0.3
    reg = register.register(seg, params=params)
    assert _parts(reg)["head"] == [1], reg.message
    assert reg.best.terms["parts"]["head"]["volume_share"] < 0.2


def test_thin_loop_backs_are_not_cut(make_seg, human):
    # hand-built legs joined at both ends are Type 2 with a free-looking end; only a
    # segment of trunk thickness is cut
    seg, _truth, _pieces = make_seg(human("T"), link_m=0.25, seg_types={0: 2, 1: 1, 4: 2, 5: 2})
    reg = register.register(seg)
    assert "free end" not in reg.message
    reg = register.register(seg, params=register.RegisterParams(free_end_cut_min_thickness_ratio=0.0))
    assert "free end" in reg.message


def test_a_short_top_piece_is_cut_too(make_seg, human):
    # the top piece 0.48 m long, 1.9 times the 0.26 m cut (standard suite hands_clasped s1:
    # 0.53 m, 2.0 times less a hair): free_end_cut_min_length_ratio 1.5 cuts it, 2 did not
    seg = _hand_on_head(make_seg, human, cut=0.45)
    off = register.register(seg, params=register.RegisterParams(free_end_cut_min_length_ratio=2.0))
    assert "free end" not in off.message and _parts(off)["head"] == [1], off.message
    reg = register.register(seg)
    got = _parts(reg)
    assert got["trunk"] == [0, 1] and got["head"] == [5] and got["left_arm"] == [2], reg.message


def test_interior_joins_serve_the_neck_from_the_upper_half_only():
    # a trunk of three pieces (0.2, 0.3, 0.1 m from its pelvis end 0): joins at 0.2 m (ends
    # 1, 2) and 0.5 m (ends 3, 4) of 0.6 m; only the upper one serves the neck. Serving the
    # pelvis too (interior_attach_both_ends) let a thigh merged into the trunk take the other
    # leg at the join on the standard suite (hand_on_knee s2, 70.8 -> 66.9 %)
    from register._register import interior_attachments

    trunk = register.default_body_model().part("trunk")
    joins = [(1, 2), (3, 4)]
    p = register.RegisterParams()
    assert interior_attachments([0.2, 0.3, 0.1], joins, 0, trunk, p) == [("neck", 3), ("neck", 4)]
    # the same chain the other way round: the 0.2 m join is now 0.4 m from the pelvis
    assert interior_attachments([0.2, 0.3, 0.1], joins, 1, trunk, p) == [("neck", 1), ("neck", 2)]
    both = register.RegisterParams(interior_attach_both_ends=True)
    assert interior_attachments([0.2, 0.3, 0.1], joins, 0, trunk, both) == [
        ("pelvis", 1), ("pelvis", 2), ("neck", 3), ("neck", 4)]


def test_a_part_at_an_interior_join_is_not_also_in_contact_with_it(make_seg, human):
    # the hanging arm's proximal end touches the join inside the trunk's chain (ends 0.1 and
    # 1.0, which interior attachment serves to the neck) and hangs from the neck there: with
    # interior_joins_at_junction that is one joint, without it the arm (and the head's end
    # near the join) also paid a contact factor each (standard suite: hand_on_head s2 70.5 ->
    # 85.0 %, sit s3 62.0 -> 67.3 % and registered correctly; docs/register.md)
    seg = _hand_on_head(make_seg, human)

    def at_join(reg):
        return {(tuple(c["a"]), tuple(c["b"])) for c in reg.best.terms["contacts"]} & {
            ((0, 1), (2, 0)), ((1, 0), (2, 0)), ((0, 1), (5, 0)), ((1, 0), (5, 0))}

    off = register.register(seg, params=register.RegisterParams(interior_joins_at_junction=False))
    reg = register.register(seg)
    assert _parts(off) == _parts(reg) and _parts(reg)["left_arm"] == [2], reg.message
    assert len(at_join(off)) == 4, off.best.terms["contacts"]
    assert not at_join(reg), reg.best.terms["contacts"]
    assert reg.best.terms["log10_p"] > off.best.terms["log10_p"] + 0.5
