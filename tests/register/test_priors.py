"""The priors beyond the paper's length and thickness: volume share (trunk) and alignment (head).

Each scenario is one that the standard suite showed: with the term switched
off the registration is wrong (asserted too, so that the scenario keeps
testing the term), with the default it is right.
"""

import json

import numpy as np
import pytest

import register
from capture import EigenbodyError


def _parts(reg):
    return {name: sorted(t["segments"]) for name, t in reg.best.terms["parts"].items()}


def test_trunk_cut_below_the_shoulders_stays_trunk(make_seg, human):
    # segmentation cut the trunk chain at 70 % of its length (standard suite: the quick
    # suite's walk, the trunk cut at a T-junction): the short upper piece, 15 % of the
    # body's nodes, fits the head's length and thickness priors merged with the head
    seg, _truth, pieces = make_seg(human("T"), link_m=0.25, split={0: 0.7})
    assert [p[0] for p in pieces[:2]] == [0, 0]  # segments 0 and 1: the trunk's pieces
    # (interior_joins_at_junction alone also gives the right answer: the arms' ends at the
    # cut no longer pay contacts with it)
    off = register.register(seg, params=register.RegisterParams(
        volume_weight=0.0, interior_joins_at_junction=False))
    assert _parts(off)["head"] == [1, 2], off.message
    vol_off = register.register(seg, params=register.RegisterParams(volume_weight=0.0))
    assert _parts(vol_off)["trunk"] == [0, 1] and _parts(vol_off)["head"] == [2], vol_off.message
    reg = register.register(seg)
    got = _parts(reg)
    assert got["trunk"] == [0, 1] and got["head"] == [2], reg.message
    assert reg.missing_parts == ()
    shares = {name: t["volume_share"] for name, t in reg.best.terms["parts"].items()}
    assert shares["trunk"] == max(shares.values()) and shares["trunk"] > 0.25


def _clasped(human):
    """A stick human whose arms segmentation found as one chain: the clasped hands
    straight out in front of the chest; the head chain long and thick (it holds the neck)."""
    chains = human("T")
    head = (np.array([[0, 0, 1.50], [0, 0, 1.86]]), 0.09)
    hands = (np.array([[0, 0.05, 1.42], [0, 0.33, 1.36]]), 0.07)
    return [chains[0], head, hands] + chains[4:]


def test_clasped_hands_are_not_the_head(make_seg, human):
    seg, _truth, _pieces = make_seg(_clasped(human), link_m=0.25)
    off = register.register(seg, params=register.RegisterParams(align_weight=0.0))
    assert _parts(off)["head"] == [2], off.message  # the world-up prior alone is fooled
    reg = register.register(seg)
    got = _parts(reg)
    assert got["trunk"] == [0] and got["head"] == [1], reg.message
    assert [2] in [got.get("left_arm"), got.get("right_arm")], reg.message
    assert reg.best.terms["parts"]["head"]["p_align"] > 0.9


def test_the_new_priors_load_and_are_checked(tmp_path):
    d = json.loads(register.builtin_model_path("human").read_text())
    m = register.default_body_model()
    assert m.part("trunk").volume is not None and m.part("head").align is not None
    assert m.part("left_arm").volume is not None and m.part("left_arm").align is None
    assert m.part("left_leg").volume is None and m.part("left_leg").align is None
    bad = json.loads(json.dumps(d))
    bad["parts"][0]["align"] = {"mean": 1.0, "sigma": 0.3}
    with pytest.raises(EigenbodyError, match="root"):
        register.body_model_from_dict(bad, "x.json")
    bad = json.loads(json.dumps(d))
    bad["parts"][0]["volume"] = {"median_ratio": 0.5, "sigma": 0}
    with pytest.raises(EigenbodyError, match="volume"):
        register.body_model_from_dict(bad, "x.json")
    bad = json.loads(json.dumps(d))
    bad["parts"][1]["align"] = {"mean": 2.0, "sigma": 0.3}
    with pytest.raises(EigenbodyError, match="align"):
        register.body_model_from_dict(bad, "x.json")
    bad = json.loads(json.dumps(d))
    bad["forward_cues"][-1]["fallback"] = "yes"
    with pytest.raises(EigenbodyError, match="fallback"):
        register.body_model_from_dict(bad, "x.json")
    assert [c.fallback for c in m.forward_cues] == [False, False, True]


def test_an_arm_does_not_take_the_top_of_the_trunk(make_seg, human):
    # the trunk cut at 80 % of its length, clasped hands in front of the chest (standard
    # suite: hands_clasped s2): the top of the trunk (a tenth of the nodes) merged with the
    # hands makes an arm-length chain; the arms' volume-share prior says no
    chains = human("T")
    head = (np.array([[0, 0, 1.50], [0, 0, 1.80]]), 0.10)
    hands = (np.array([[0, 0.10, 1.40], [0, 0.40, 1.34]]), 0.07)
    seg, _truth, pieces = make_seg([chains[0], head, hands] + chains[4:], link_m=0.25,
                                   split={0: 0.8})
    assert [p[0] for p in pieces[:2]] == [0, 0]
    d = json.loads(register.builtin_model_path("human").read_text())
    for p in d["parts"]:
        if p["name"].endswith("_arm"):
            p.pop("volume")
    no_arm_volume = register.body_model_from_dict(d, "no-arm-volume")
    off = register.register(seg, no_arm_volume,
                            register.RegisterParams(interior_joins_at_junction=False))
    assert [1, 3] in _parts(off).values(), off.message
    # interior_joins_at_junction alone keeps the trunk whole here too
    assert _parts(register.register(seg, no_arm_volume))["trunk"] == [0, 1]
    reg = register.register(seg)
    got = _parts(reg)
    assert got["trunk"] == [0, 1] and got["head"] == [2], reg.message
    assert [3] in [got.get("left_arm"), got.get("right_arm")], reg.message


def _kneeling(human):
    """Stick human kneeling: pelvis at 0.5 m, thighs down to the knees on the floor, shins
    back; segmentation cut each leg at the knee, the thigh 2.8 times as thick as the shin
    (the visual hull fills the crotch)."""
    chains = [(poly + [0, 0, -0.40], r) for poly, r in human("T")[:4]]
    for sgn in (-1, 1):
        hip, knee = np.array([0.10 * sgn, 0, 0.50]), np.array([0.11 * sgn, 0.02, 0.08])
        ankle, toe = np.array([0.11 * sgn, -0.40, 0.06]), np.array([0.11 * sgn, -0.48, 0.0])
        chains.append((np.array([hip, knee]), 0.09))
        chains.append((np.array([knee + [0, -0.03, 0], ankle, toe]), 0.04))
    return chains


def test_leg_cut_at_a_bent_knee_is_merged(make_seg, human):
    seg, _truth, pieces = make_seg(_kneeling(human), link_m=0.25)
    assert len(seg.segments) == 8
    th = [s.mean_thickness_m for s in seg.segments]
    assert 2.0 < th[4] / th[5] < 3.0  # beyond the old merge limit of 2
    off = register.register(seg, params=register.RegisterParams(merge_max_thickness_ratio=2.0))
    assert sorted(off.best.terms["leftover"]) == [5, 7], off.message
    reg = register.register(seg)
    got = _parts(reg)
    assert sorted([got["left_leg"], got["right_leg"]]) == [[4, 5], [6, 7]], reg.message
    assert reg.missing_parts == () and not reg.best.terms["leftover"]
    # the knee is found at the bend of the merged chain
    for side, sgn in (("left", -1), ("right", 1)):
        knee = reg.joints_world[f"{side}_knee"]
        assert np.linalg.norm(knee - [0.11 * sgn, 0.0, 0.08]) < 0.1, (side, knee)


def _sitting(human):
    """Stick human sitting on the floor, legs stretched out in front (+y), toes up: no foot
    offset across the shin, no bent knee. Chains listed trunk, head, right arm, left arm,
    left leg, right leg (so that the enumeration's canonical naming is wrong for the arms)."""
    ch = [(poly + [0, 0, -0.85], r) for poly, r in human("A")[:4]]
    ch = [ch[0], ch[1], ch[3], ch[2]]
    for sgn in (-1, 1):
        hip = np.array([0.10 * sgn, 0.0, 0.10])
        knee, ankle = hip + [0.01 * sgn, 0.40, -0.02], hip + [0.01 * sgn, 0.81, -0.03]
        ch.append((np.array([hip, knee, ankle, ankle + [0, 0.02, 0.16]]), 0.065))
    return ch


@pytest.mark.parametrize("heading", [0.0, 200.0])
def test_sitting_legs_name_the_sides_consistently(make_seg, human, heading):
    h = np.radians(heading)
    rz = np.array([[np.cos(h), -np.sin(h), 0], [np.sin(h), np.cos(h), 0], [0, 0, 1]])
    seg, _truth, pieces = make_seg([(p @ rz.T, r) for p, r in _sitting(human)], link_m=0.25)
    d = json.loads(register.builtin_model_path("human").read_text())
    d["forward_cues"] = [c for c in d["forward_cues"] if not c.get("fallback")]
    off = register.register(seg, register.body_model_from_dict(d, "no-fallback"))
    assert "arbitrary" in off.message
    reg = register.register(seg)
    assert "fallback" in reg.message and not reg.left_right_confident
    # subject's left is -x before the turn: chains 3 (left arm) and 4 (left leg)
    got = _parts(reg)
    assert got["left_arm"] == [3] and got["left_leg"] == [4], reg.message
    assert got["right_arm"] == [2] and got["right_leg"] == [5], reg.message
    assert _parts(off)["left_arm"] == [2]  # without the fallback: named against the legs


def test_two_legs_joined_at_the_feet_are_not_one_leg(make_seg, human):
    # feet together, toes forward; the right leg's chain stops 45 cm below the pelvis (its
    # thigh left in the trunk, standard suite: crouch s3, sit s3): without the turn limit the
    # two shins, joined toe to toe (a U-turn), make one long "left leg"
    chains = human("A")[:4]
    for sgn in (-1, 1):
        hip = np.array([0.10 * sgn, 0, 0.90 if sgn < 0 else 0.45])
        knee, ankle = np.array([0.11 * sgn, 0.02, 0.50]), np.array([0.05 * sgn, 0, 0.09])
        chains.append((np.array([hip, knee, ankle, [0.04 * sgn, 0.17, 0.05]]), 0.065))
    seg, _truth, _pieces = make_seg(chains, link_m=0.3)
    assert len(seg.segments) == 6
    off = register.register(seg, params=register.RegisterParams(merge_max_turn_deg=180.0))
    assert [4, 5] in _parts(off).values(), off.message
    assert max(t["turn_deg"] for t in off.best.terms["parts"].values()) > 150
    reg = register.register(seg)
    got = _parts(reg)
    assert all(len(v) == 1 for v in got.values()), reg.message
    assert got["trunk"] == [0] and got["head"] == [1]
    assert [4] in [got.get("left_leg"), got.get("right_leg")], reg.message


def test_turn_limit_is_checked():
    with pytest.raises(EigenbodyError, match="merge_max_turn_deg"):
        register.RegisterParams(merge_max_turn_deg=200.0)
