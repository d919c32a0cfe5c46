"""carve.clean_masks and CarveParams.mask_speck_px / mask_pinhole_px (silhouette specks and pinholes)."""

import numpy as np
import pytest

from carve import CarveParams, carve_frame, clean_masks


def _body_mask():
    m = np.zeros((60, 80), bool)
    m[10:50, 20:60] = True
    return m


def _disc(m, centre_vu, radius_px, value):
    vv, uu = np.mgrid[0 : m.shape[0], 0 : m.shape[1]]
    m[(vv - centre_vu[0]) ** 2 + (uu - centre_vu[1]) ** 2 <= radius_px**2] = value


def test_clean_masks_drops_specks_and_fills_only_small_deep_enclosed_holes():
    m = _body_mask()
    m[2, 2] = True  # 1-px speck
    m[3:5, 70:72] = True  # 4-px speck
    _disc(m, (20, 30), 3, False)  # 29-px hole, 3.16 px deep: filled
    m[40, 25:35] = False  # 10-px sliver, 1 px deep (limbs that nearly touch): kept
    _disc(m, (36, 48), 5, False)  # 81-px hole: too large, kept
    m[10:14, 55:60] = False  # notch open to the outside: kept
    before = m.copy()
    out, rep = clean_masks({"a": m}, CarveParams(mask_speck_px=5, mask_pinhole_px=40))
    assert np.array_equal(m, before)  # the input is not modified
    expected = before.copy()
    expected[2, 2] = False
    expected[3:5, 70:72] = False
    _disc(expected, (20, 30), 3, True)
    assert np.array_equal(out["a"], expected)
    assert rep == {"mask_specks_removed": 2, "mask_speck_px_removed": 5,
                   "mask_pinholes_filled": 1, "mask_pinhole_px_filled": 29}
    # depth 0: every enclosed hole up to the area, the sliver too
    out, rep = clean_masks({"a": m}, CarveParams(mask_pinhole_px=40, mask_pinhole_depth_px=0.0))
    assert out["a"][40, 25:35].all() and rep["mask_pinholes_filled"] == 2


def test_clean_masks_keeps_a_mask_that_is_only_specks_and_can_be_turned_off():
    m = np.zeros((20, 20), bool)
    m[3, 3] = m[10, 12] = True
    out, rep = clean_masks({"a": m}, CarveParams(mask_speck_px=5, mask_pinhole_px=20))
    assert np.array_equal(out["a"], m) and rep["mask_specks_removed"] == 0
    noisy = _body_mask()
    noisy[1, 1] = True
    noisy[30, 30] = False
    _disc(noisy, (25, 40), 3, False)
    out, rep = clean_masks({"a": noisy}, CarveParams(mask_speck_px=0, mask_pinhole_px=0))
    assert np.array_equal(out["a"], noisy) and sum(rep.values()) == 0
    out, rep = clean_masks({"a": noisy}, CarveParams())  # the defaults drop the speck only
    expected = noisy.copy()
    expected[1, 1] = False
    assert np.array_equal(out["a"], expected)
    out, rep = clean_masks({"a": noisy}, CarveParams(mask_pinhole_px=40))  # and the disc
    _disc(expected, (25, 40), 3, True)
    expected[30, 30] = False  # a one-pixel hole is 1 px deep: kept, as the slivers between limbs are
    assert np.array_equal(out["a"], expected)


@pytest.fixture(scope="module")
def sphere_scene(scene_tools):
    rig = scene_tools.ring_rig(6, radius=3.0, heights=(-1.3, 1.3), f=600.0, size=(640, 480))
    sils = {c.name: scene_tools.sphere_silhouette_conservative(c, (0, 0, 0), 0.3) for c in rig}
    return rig, sils


def _salt_and_pepper(sils, rng, n_salt=40, n_pepper=3):
    out = {}
    for name, m in sils.items():
        m = m.copy()
        h, w = m.shape
        bg = np.argwhere(~m)
        for v, u in bg[rng.choice(len(bg), n_salt, replace=False)]:
            m[v, u] = True  # isolated salt pixels (almost all far from the subject)
        inner = np.argwhere(m)
        inner = inner[(inner[:, 0] % 20 == 0) & (inner[:, 1] % 20 == 0)]  # spaced apart
        for v, u in inner[rng.choice(len(inner), n_pepper, replace=False)]:
            if m[v - 3 : v + 4, u - 3 : u + 4].all():
                m[v - 1 : v + 2, u - 1 : u + 2] = False  # 3x3 pinholes inside the silhouette
        out[name] = m
    return out


def test_specks_and_pinholes_no_longer_grow_the_box_or_cut_rays(sphere_scene):
    rig, sils = sphere_scene
    noisy = _salt_and_pepper(sils, np.random.default_rng(0))
    n_pinholes = sum(int((sils[n] & ~noisy[n]).sum()) for n in sils) // 9
    assert n_pinholes >= 6
    p = dict(voxel_size_m=0.02, mask_speck_px=0, mask_pinhole_px=0)  # off: the classical visual hull
    fix = dict(mask_speck_px=3, mask_pinhole_px=9, mask_pinhole_depth_px=1.5)  # 3x3 holes: 2 px deep
    clean = carve_frame(rig, sils, CarveParams(**p))
    raw = carve_frame(rig, noisy, CarveParams(**p))
    fixed = carve_frame(rig, noisy, CarveParams(**{**p, **fix}))

    def box_m3(res):
        lo, hi = res.bounds_m
        return float(np.prod(hi - lo))

    # salt far from the subject widens every camera's cone: the automatic box grows
    assert box_m3(raw) > 4 * box_m3(clean)
    # with the clean-up the box and the hull are those of the clean silhouettes
    np.testing.assert_allclose(fixed.bounds_m[0], clean.bounds_m[0])
    np.testing.assert_allclose(fixed.bounds_m[1], clean.bounds_m[1])
    assert np.array_equal(fixed.grid.occupancy, clean.grid.occupancy)
    assert fixed.cleanup["mask_specks_removed"] >= 6 * 39
    assert fixed.cleanup["mask_pinholes_filled"] == n_pinholes
    # in the clean box, the pinholes cut rays of voxels out of the sphere; the clean-up puts them back
    box = clean.bounds_m
    cut = carve_frame(rig, noisy, CarveParams(**p), box).grid.occupancy
    assert cut.sum() <= clean.grid.occupancy.sum() - n_pinholes
    assert not (cut & ~clean.grid.occupancy).any()
    assert np.array_equal(carve_frame(rig, noisy, CarveParams(**{**p, **fix}), box).grid.occupancy,
                          clean.grid.occupancy)


@pytest.mark.parametrize("field,value", [("mask_speck_px", -1), ("mask_pinhole_px", 2.5),
                                         ("mask_pinhole_depth_px", -0.5), ("mask_pinhole_depth_px", "3")])
def test_bad_mask_cleanup_parameters_are_clear_errors(field, value):
    from capture import EigenbodyError

    with pytest.raises(EigenbodyError, match=f"CarveParams.{field}"):
        CarveParams(**{field: value})
