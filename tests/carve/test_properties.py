"""Property tests over random rigs and shapes (small grids and images, so they stay quick)."""

import numpy as np
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from capture import Rig
from carve import CarveParams, carve_dense, carve_octree, grid_for_bounds

BOUNDS = (np.full(3, -0.8), np.full(3, 0.8))


@st.composite
def scenes(draw):
    n_cams = draw(st.integers(2, 5))
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    cams = []
    for i in range(n_cams):
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        centre = d * rng.uniform(2.0, 4.0)
        target = rng.uniform(-0.3, 0.3, 3)
        w = int(rng.integers(40, 90))
        h = int(rng.integers(30, 70))
        dist = ()
        if rng.random() < 0.5:
            dist = (rng.uniform(-0.2, 0.1), rng.uniform(-0.03, 0.03), rng.uniform(-0.003, 0.003),
                    rng.uniform(-0.003, 0.003), 0.0)
        cams.append(dict(name=f"c{i}", centre=centre, target=target, f=rng.uniform(40, 120),
                         size=(w, h), dist=dist))
    n_ell = int(rng.integers(1, 4))
    ellipsoids = [(rng.uniform(-0.4, 0.4, 3), rng.uniform(0.05, 0.4, 3)) for _ in range(n_ell)]
    voxel = float(rng.uniform(0.04, 0.09))
    offset = rng.uniform(0, voxel, 3)
    params = draw(st.sampled_from([
        CarveParams(outside_image="carve"),
        CarveParams(outside_image="no_vote", min_views=0),
        CarveParams(outside_image="carve", tolerance=1),
        CarveParams(outside_image="no_vote", min_views=0, tolerance=1),
        CarveParams(),
    ]))
    return cams, ellipsoids, voxel, offset, params


def _build(scene_tools, cams, ellipsoids):
    rig = Rig(tuple(scene_tools.look_at(c["name"], c["centre"], c["target"], f=c["f"],
                                        size=c["size"], dist=c["dist"]) for c in cams))
    sils = {c.name: scene_tools.ellipsoid_silhouette(c, ellipsoids) for c in rig}
    return rig, sils


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(scenes())
def test_adding_a_camera_never_adds_a_voxel(scene_tools, scene):
    cams, ellipsoids, voxel, offset, params = scene
    rig, sils = _build(scene_tools, cams, ellipsoids)
    fewer = Rig(rig.cameras[:-1])
    origin, shape = grid_for_bounds((BOUNDS[0] + offset, BOUNDS[1]), voxel)
    occ_all = carve_octree(rig, sils, origin, voxel, shape, params)
    occ_fewer = carve_octree(fewer, {c.name: sils[c.name] for c in fewer}, origin, voxel, shape, params)
    event(f"new camera removed voxels: {bool((occ_fewer & ~occ_all).any())}")
    event(f"result non-empty: {bool(occ_all.any())}")
    # Rejections only grow with a camera; views grow too, so a voxel that too few
    # old cameras saw (fewer than min_views) may become seen and kept: the
    # property holds on the voxels the old rig saw at least min_views times.
    ones = {c.name: np.ones_like(sils[c.name]) for c in fewer}
    enough_views = carve_dense(fewer, ones, origin, voxel, shape,
                               CarveParams(outside_image="no_vote", min_views=params.min_views))
    assert not (occ_all & ~occ_fewer & enough_views).any()
    if params.min_views == 0:
        assert enough_views.all()
    # and the octree is exact on the same random scene
    np.testing.assert_array_equal(occ_all, carve_dense(rig, sils, origin, voxel, shape, params))
