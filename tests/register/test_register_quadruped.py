"""The second body graph (register/models/quadruped.json) registers a capsule quadruped."""

import numpy as np
import pytest

import register

QUAD_PARTS = ("body", "head", "front_left_leg", "front_right_leg", "hind_left_leg",
              "hind_right_leg", "tail")


def _rz(deg):
    h = np.radians(deg)
    return np.array([[np.cos(h), -np.sin(h), 0], [np.sin(h), np.cos(h), 0], [0, 0, 1]])


@pytest.mark.parametrize("heading", [0.0, 75.0, 200.0])
def test_quadruped_hand_built(make_seg, quadruped, heading):
    chains = [(p @ _rz(heading).T, r) for p, r in quadruped()]
    seg, truth, pieces = make_seg(chains, voxel_m=0.03, link_m=0.3)
    model = register.load_body_model("quadruped")
    reg = register.register(seg, model)
    assert reg.ok, reg.message
    orig = reg.info["split_from"]
    got = {name: {pieces[orig[s]][0] for s in t["segments"]} for name, t in reg.best.terms["parts"].items()}
    assert got == {name: {i} for i, name in enumerate(QUAD_PARTS)}, reg.message
    assert reg.left_right_confident, reg.message
    ids = np.array([model.part(n).label_id for n in QUAD_PARTS])
    assert np.mean(reg.labels == ids[truth]) > 0.9
    assert set(reg.joints_world) == {j.name for j in model.joints}
    # the nose is at the front: along the body's forward direction from the withers
    fwd = _rz(heading) @ np.array([0.0, 1.0, 0.0])
    assert (reg.joints_world["nose"] - reg.joints_world["withers"]) @ fwd > 0.1


def test_quadruped_human_model_does_not_fit_as_well(make_seg, quadruped):
    seg, _truth, _pieces = make_seg(quadruped(), voxel_m=0.03, link_m=0.3)
    q = register.register(seg, register.load_body_model("quadruped"))
    h = register.register(seg)
    # Eq. 1 before normalisation: the right graph explains the chains far better
    assert q.best.terms["log10_p"] > h.best.terms["log10_p"] + 2
