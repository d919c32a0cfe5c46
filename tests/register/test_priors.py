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
    off = register.register(seg, params=register.RegisterParams(volume_weight=0.0))
    assert _parts(off)["head"] == [1, 2], off.message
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
    head = (np.array([[0, 0, 1.50], [0, 0, 1.86]]), 0.11)
    hands = (np.array([[0, 0.05, 1.42], [0, 0.33, 1.36]]), 0.08)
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
    assert m.part("left_arm").volume is None and m.part("left_arm").align is None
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
