"""Rig generators: names, aim, intrinsics from the field of view, perturbation."""

import numpy as np
import pytest

import synth
from capture import EigenbodyError


def test_intrinsics_from_fov():
    K = synth.intrinsics_from_fov(640, 480, 60.0)
    # The image edges (pixel borders at -0.5 and w - 0.5) are at +-30 degrees.
    assert np.degrees(np.arctan((640 - 0.5 - K[0, 2]) / K[0, 0])) == pytest.approx(30.0, abs=1e-9)
    assert (K[0, 2], K[1, 2]) == (319.5, 239.5) and K[0, 0] == K[1, 1]
    with pytest.raises(EigenbodyError, match="fov_deg"):
        synth.intrinsics_from_fov(640, 480, 0.0)


@pytest.mark.parametrize("make", [
    lambda: synth.ring_rig(6, 320, 240),
    lambda: synth.ring_rig(7, 320, 240, rings=2),
    lambda: synth.dome_rig(9, 320, 240),
    lambda: synth.rig_from_positions([[2.0, 2.0, 1.0], [-3.0, 0.5, 2.5]], 320, 240),
])
def test_cameras_are_named_and_aim_at_the_look_at_point(make):
    rig = make()
    assert rig.names == [f"cam{i:02d}" for i in range(len(rig))]
    look = np.array(synth.DEFAULTS.look_at_m)
    for cam in rig:
        uv, z = cam.project(look[None], return_depth=True)
        np.testing.assert_allclose(uv[0], cam.K[:2, 2], atol=1e-6)
        assert z[0] > 0
        # World up is up in the image (v decreases going up).
        up = cam.project((look + [0.0, 0.0, 0.2])[None])[0]
        assert up[1] < uv[0][1] and abs(up[0] - uv[0][0]) < 1e-6
    centres = np.array([c.center_world for c in rig])
    assert len(np.unique(np.round(centres, 6), axis=0)) == len(rig)


def test_ring_geometry_and_start_azimuth():
    rig = synth.ring_rig(4, 64, 48, radius_m=3.0, height_m=1.2, look_at_m=(0.5, 0.0, 1.0))
    c = np.array([cam.center_world for cam in rig])
    np.testing.assert_allclose(np.hypot(c[:, 0] - 0.5, c[:, 1]), 3.0)
    np.testing.assert_allclose(c[:, 2], 1.2)
    np.testing.assert_allclose(c[0], [0.5, 3.0, 1.2], atol=1e-12)  # in front of heading 0
    np.testing.assert_allclose(c[1], [-2.5, 0.0, 1.2], atol=1e-12)  # counter-clockwise
    two = synth.ring_rig(8, 64, 48, rings=2, height_m=1.5, ring_spacing_m=1.0)
    assert sorted(set(np.round([cam.center_world[2] for cam in two], 9))) == [1.0, 2.0]


def test_perturbation_is_seeded_and_small():
    rig = synth.ring_rig(5, 320, 240)
    a = synth.perturb_rig(rig, 1.0, seed=3)
    b = synth.perturb_rig(rig, 1.0, seed=3)
    c = synth.perturb_rig(rig, 1.0, seed=4)
    for ca, cb, cc, c0 in zip(a, b, c, rig, strict=True):
        np.testing.assert_array_equal(ca.R, cb.R)
        assert not np.allclose(ca.R, cc.R)
        ang = np.degrees(np.arccos(np.clip((np.trace(ca.R @ c0.R.T) - 1) / 2, -1, 1)))
        assert 0.0 < ang < 3.0
        assert np.linalg.norm(ca.center_world - c0.center_world) < 0.06
    assert synth.ring_rig(5, 320, 240, perturb=1.0, seed=3)[2].t.tolist() == a[2].t.tolist()


def test_bad_rig_arguments():
    with pytest.raises(EigenbodyError, match="n_cameras"):
        synth.ring_rig(0)
    with pytest.raises(EigenbodyError, match="rings"):
        synth.ring_rig(2, rings=3)
    with pytest.raises(EigenbodyError, match="positions_world"):
        synth.rig_from_positions(np.zeros((2, 2)))
    with pytest.raises(EigenbodyError, match="coincide"):
        synth.rig_from_positions([synth.DEFAULTS.look_at_m])
