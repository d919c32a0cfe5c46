import numpy as np
import pytest

from capture import Camera, EigenbodyError, Rig
from carve import (
    CarveParams,
    carve_dense,
    carve_frame,
    carve_octree,
    clean_occupancy,
    compute_bounds,
    grid_for_bounds,
)
from carve._project import voxel_votes

SPHERE_R = 0.3


@pytest.fixture(scope="module")
def sphere_scene(scene_tools):
    rig = scene_tools.ring_rig(6, radius=3.0, heights=(-1.3, 1.3), f=600.0, size=(640, 480))
    sils = {c.name: scene_tools.sphere_silhouette_conservative(c, (0, 0, 0), SPHERE_R) for c in rig}
    return rig, sils


@pytest.fixture(scope="module")
def mannequin_scene(scene_tools):
    # distortion on some cameras: barrel, pincushion with tangential, rational
    dists = [(), (-0.12, 0.03, 0.0, 0.0, 0.0), (0.05, -0.01, 0.002, -0.001, 0.0), (),
             (-0.2, 0.05, 0.001, 0.001, -0.005, 0.01, 0.0, 0.0)]
    cams = []
    for i in range(10):
        a = 2 * np.pi * i / 10
        c = (2.6 * np.cos(a), 2.6 * np.sin(a), 1.4 if i % 2 else -0.6)
        cams.append(scene_tools.look_at(f"cam{i:02d}", c, (0, 0, 0.05), f=180.0, size=(200, 150),
                                        dist=dists[i % len(dists)]))
    rig = Rig(tuple(cams))
    sils = {c.name: scene_tools.ellipsoid_silhouette(c, scene_tools.MANNEQUIN) for c in rig}
    return rig, sils


def test_sphere_carves_to_a_hull_holding_the_sphere(sphere_scene):
    rig, sils = sphere_scene
    res = carve_frame(rig, sils, CarveParams(voxel_size_m=0.02))
    assert res.ok, res.message
    grid = res.grid
    lo, hi = grid.bounds_m
    assert np.all(lo < -SPHERE_R) and np.all(hi > SPHERE_R)
    ijk = np.argwhere(np.ones(grid.shape, bool))
    inside = (np.linalg.norm(grid.index_to_world(ijk), axis=1) <= SPHERE_R).reshape(grid.shape)
    assert inside.sum() > 10000
    missing = inside & ~grid.occupancy
    assert not missing.any(), f"{missing.sum()} voxel centres inside the sphere were carved"
    iou = (inside & grid.occupancy).sum() / (inside | grid.occupancy).sum()
    assert iou >= 0.9, iou
    assert res.n_voxels == grid.count and res.volume_m3 == pytest.approx(grid.count * 0.02**3)
    assert res.volume_m3 == pytest.approx(4 / 3 * np.pi * SPHERE_R**3, rel=0.12)
    assert set(res.reprojection_iou) == set(rig.names)
    assert min(res.reprojection_iou.values()) > 0.85, res.reprojection_iou
    assert res.cleanup["components"] == 1 and res.cleanup["voxels_removed"] == 0


def test_octree_equals_dense_on_the_sphere(sphere_scene):
    rig, sils = sphere_scene
    bounds = compute_bounds(rig, sils, 0.05)
    origin, shape = grid_for_bounds(bounds, 0.01)
    np.testing.assert_array_equal(
        carve_octree(rig, sils, origin, 0.01, shape), carve_dense(rig, sils, origin, 0.01, shape)
    )


@pytest.mark.parametrize(
    "params",
    [
        CarveParams(),
        CarveParams(outside_image="carve"),
        CarveParams(tolerance=1),
        CarveParams(tolerance=2, min_views=3),
        CarveParams(min_views=0, outside_image="no_vote"),
    ],
    ids=["default", "carve-outside", "tolerance1", "tolerance2-views3", "views0"],
)
def test_octree_equals_dense_with_distortion(mannequin_scene, params):
    rig, sils = mannequin_scene
    # bounds wider than any camera sees, and grid offset by a fraction of a voxel
    lo, hi = np.array([-1.5, -1.4, -1.6]), np.array([1.3, 1.5, 1.7])
    origin, shape = grid_for_bounds((lo + 0.0037, hi), 0.028)
    dense = carve_dense(rig, sils, origin, 0.028, shape, params)
    octree = carve_octree(rig, sils, origin, 0.028, shape, params)
    assert dense.sum() > 1000
    np.testing.assert_array_equal(octree, dense)


def test_voxel_votes_agree_with_camera_project(mannequin_scene):
    rig, sils = mannequin_scene
    rng = np.random.default_rng(0)
    pts = rng.uniform(-1, 1, (5000, 3))
    for cam in rig:
        seen, on = voxel_votes(cam, sils[cam.name], pts[:, 0], pts[:, 1], pts[:, 2])
        pix, z = cam.project(pts, return_depth=True)
        in_img = (z > 0) & cam.in_image(pix)
        assert np.array_equal(seen, in_img)
        q = np.floor(pix[in_img] + 0.5).astype(int)
        assert np.array_equal(on[in_img], sils[cam.name][q[:, 1], q[:, 0]])


def test_tolerance_recovers_a_limb_cut_by_one_bad_silhouette(mannequin_scene, scene_tools):
    rig, sils = mannequin_scene
    arm = scene_tools.MANNEQUIN[2]
    bad = dict(sils)
    bad["cam03"] = sils["cam03"] & ~scene_tools.ellipsoid_silhouette(rig["cam03"], [arm])
    assert bad["cam03"].sum() < sils["cam03"].sum()
    p = dict(voxel_size_m=0.02, keep_components="all")
    bounds = (np.array([-0.8, -0.5, -1.0]), np.array([0.8, 0.5, 0.8]))

    def arm_voxels(res):
        c = res.grid.occupied_centers()
        d = ((c - arm[0]) / arm[1]) ** 2
        return int(np.count_nonzero(d.sum(1) <= 0.5))

    clean = arm_voxels(carve_frame(rig, sils, CarveParams(**p), bounds))
    cut = arm_voxels(carve_frame(rig, bad, CarveParams(**p), bounds))
    kept = arm_voxels(carve_frame(rig, bad, CarveParams(tolerance=1, **p), bounds))
    assert clean > 50
    assert cut < 0.2 * clean
    assert kept >= clean
    # automatic bounds with a tolerance still hold the limb
    res = carve_frame(rig, bad, CarveParams(tolerance=1, voxel_size_m=0.02))
    assert arm_voxels(res) >= clean


def test_empty_silhouette_gives_an_empty_grid_naming_the_camera(mannequin_scene):
    rig, sils = mannequin_scene
    bad = dict(sils)
    bad["cam04"] = np.zeros_like(sils["cam04"])
    res = carve_frame(rig, bad)
    assert not res.ok
    assert "cam04" in res.message and "empty" in res.message
    assert res.grid.count == 0 and res.n_voxels == 0 and res.volume_m3 == 0
    assert res.grid.shape != (1, 1, 1)  # sized by what the other cameras see
    # with explicit bounds too
    res = carve_frame(rig, bad, CarveParams(), (np.full(3, -1.0), np.full(3, 1.0)))
    assert not res.ok and "cam04" in res.message and res.grid.count == 0
    # and a tolerance of one lets the others carve
    res = carve_frame(rig, bad, CarveParams(tolerance=1))
    assert res.ok and res.n_voxels > 1000


def test_mask_of_wrong_size_is_a_clear_error(mannequin_scene):
    rig, sils = mannequin_scene
    bad = dict(sils)
    bad["cam02"] = np.zeros((10, 20), bool)
    with pytest.raises(EigenbodyError, match=r"cam02.*20x10.*200x150"):
        carve_frame(rig, bad)
    with pytest.raises(EigenbodyError, match="no mask for camera"):
        carve_frame(rig, {k: v for k, v in sils.items() if k != "cam01"})
    with pytest.raises(EigenbodyError, match="voxel_size_m"):
        CarveParams(voxel_size_m=-1)
    with pytest.raises(EigenbodyError, match="outside_image"):
        CarveParams(outside_image="maybe")
    with pytest.raises(EigenbodyError, match="bounds_m"):
        carve_frame(rig, sils, CarveParams(), (np.zeros(3), np.zeros(3)))


def test_bounds_hold_the_sphere_and_are_tight(sphere_scene):
    rig, sils = sphere_scene
    lo, hi = compute_bounds(rig, sils, 0.0)
    assert np.all(lo <= -SPHERE_R) and np.all(hi >= SPHERE_R)
    assert np.all(lo > -SPHERE_R - 0.1) and np.all(hi < SPHERE_R + 0.1)
    lo2, hi2 = compute_bounds(rig, sils, 0.05)
    np.testing.assert_allclose(lo2, lo - 0.05)
    np.testing.assert_allclose(hi2, hi + 0.05)


def test_cones_that_do_not_meet_give_a_message(scene_tools):
    # two cameras face each other; one sees a blob above its axis, the other below
    a = scene_tools.look_at("a", (3.0, 0, 0), (0, 0, 0), f=150.0, size=(80, 60))
    b = scene_tools.look_at("b", (-3.0, 0, 0), (0, 0, 0), f=150.0, size=(80, 60))
    rig = Rig((a, b))
    top, bottom = np.zeros((60, 80), bool), np.zeros((60, 80), bool)
    top[5:15, 35:45] = True
    bottom[45:55, 35:45] = True
    sils = {"a": top, "b": bottom}
    res = carve_frame(rig, sils)
    assert not res.ok and "do not intersect" in res.message and res.grid.count == 0
    with pytest.raises(EigenbodyError, match="do not intersect"):
        compute_bounds(rig, sils, 0.0)


def test_cleanup_removes_small_parts_and_fills_holes():
    occ = np.zeros((20, 20, 20), bool)
    occ[2:12, 2:12, 2:12] = True
    occ[5:8, 5:8, 5:8] = False  # a cavity of 27 voxels
    occ[15:17, 15:17, 15:17] = True  # a speck of 8 voxels
    out, rep = clean_occupancy(occ, CarveParams())
    assert rep["components"] == 2 and rep["components_removed"] == 1
    assert rep["voxels_removed"] == 8 and rep["removed_component_sizes"] == [8]
    assert rep["holes_filled"] == 1 and rep["voxels_filled"] == 27
    assert out.sum() == 1000 and out[2:12, 2:12, 2:12].all()
    out, rep = clean_occupancy(occ, CarveParams(keep_components="min_size", min_component_voxels=5,
                                                fill_holes=False))
    assert rep["components_removed"] == 0 and out.sum() == occ.sum()
    out, rep = clean_occupancy(occ, CarveParams(keep_components="min_size", min_component_voxels=9))
    assert rep["voxels_removed"] == 8 and out.sum() == 1000


def test_camera_behind_the_volume_and_outside_image_modes(scene_tools):
    # one camera looks away from the subject: it never sees it
    rig0 = scene_tools.ring_rig(4, radius=2.5, heights=(0.3,), f=120.0, size=(96, 72))
    away = scene_tools.look_at("away", (0, -3.0, 0), (0, -6.0, 0), f=120.0, size=(96, 72))
    rig = Rig((*rig0.cameras, away))
    ell = [((0, 0, 0), (0.3, 0.2, 0.4))]
    sils = {c.name: scene_tools.ellipsoid_silhouette(c, ell) for c in rig}
    bounds = (np.full(3, -0.7), np.full(3, 0.7))
    p = CarveParams(voxel_size_m=0.04, keep_components="all", fill_holes=False)
    ref = carve_frame(rig0, {n: sils[n] for n in rig0.names}, p, bounds)
    nv = carve_frame(rig, sils, p, bounds)
    assert nv.ok and np.array_equal(nv.grid.occupancy, ref.grid.occupancy)
    cv = carve_frame(rig, sils, CarveParams(voxel_size_m=0.04, outside_image="carve"), bounds)
    assert not cv.ok and cv.grid.count == 0
    for params in (p, CarveParams(voxel_size_m=0.04, outside_image="carve")):
        origin, shape = grid_for_bounds(bounds, 0.04)
        np.testing.assert_array_equal(carve_octree(rig, sils, origin, 0.04, shape, params),
                                      carve_dense(rig, sils, origin, 0.04, shape, params))


def test_pinhole_camera_with_skew(scene_tools):
    base = scene_tools.ring_rig(5, radius=2.5, heights=(0.4, -0.5), f=140.0, size=(100, 80))
    cams = []
    for i, c in enumerate(base):
        K = c.K.copy()
        K[0, 1] = 3.0 * (i % 3 - 1)
        K[1, 1] *= 1.1
        cams.append(Camera(c.name, K, c.dist, c.width, c.height, c.R, c.t))
    rig = Rig(tuple(cams))
    sils = {c.name: scene_tools.ellipsoid_silhouette(c, scene_tools.MANNEQUIN) for c in rig}
    origin, shape = grid_for_bounds((np.full(3, -1.0), np.full(3, 1.0)), 0.03)
    for params in (CarveParams(), CarveParams(tolerance=1)):
        d = carve_dense(rig, sils, origin, 0.03, shape, params)
        assert d.sum() > 500
        np.testing.assert_array_equal(carve_octree(rig, sils, origin, 0.03, shape, params), d)


@pytest.mark.parametrize("shape", [(1, 1, 1), (3, 17, 70), (40, 1, 33)])
def test_octree_equals_dense_on_thin_and_odd_grids(mannequin_scene, shape):
    rig, sils = mannequin_scene
    origin = np.array([-0.1, 0.0, -0.5])
    d = carve_dense(rig, sils, origin, 0.0251, shape)
    np.testing.assert_array_equal(carve_octree(rig, sils, origin, 0.0251, shape), d)
    assert shape == (1, 1, 1) or d.any()


def test_bounds_leave_out_cameras_whose_silhouette_is_clipped(scene_tools):
    ell = [((0, 0, 0), (0.3, 0.2, 0.5))]
    wide = scene_tools.ring_rig(3, radius=3.0, heights=(0.5,), f=120.0, size=(96, 72))
    close = scene_tools.look_at("close", (0, -1.2, 0.0), (0, 0, 0), f=200.0, size=(96, 72))
    rig = Rig((*wide.cameras, close))
    sils = {c.name: scene_tools.ellipsoid_silhouette(c, ell) for c in rig}
    assert sils["close"][0].any() and sils["close"][-1].any()  # clipped top and bottom
    bounds = compute_bounds(rig, sils, 0.0)
    alone = compute_bounds(wide, {n: sils[n] for n in wide.names}, 0.0)
    np.testing.assert_allclose(bounds[0], alone[0])
    np.testing.assert_allclose(bounds[1], alone[1])
    # with "carve" the clipped view bounds the box too (outside its image is carved)
    lo, hi = compute_bounds(rig, sils, 0.0, params=CarveParams(outside_image="carve"))
    assert hi[2] - lo[2] < alone[1][2] - alone[0][2]
    # when every view is clipped they are used anyway, and the message says so
    near = Rig(tuple(scene_tools.look_at(f"n{i}", c, (0, 0, 0), f=200.0, size=(96, 72))
                     for i, c in enumerate([(1.2, 0, 0), (0, 1.2, 0), (-1.2, 0, 0)])))
    sils = {c.name: scene_tools.ellipsoid_silhouette(c, ell) for c in near}
    res = carve_frame(near, sils, CarveParams(voxel_size_m=0.04))
    assert res.ok and "touches the image border" in res.message


def test_masks_may_be_uint8_or_strided(mannequin_scene):
    rig, sils = mannequin_scene
    p = CarveParams(voxel_size_m=0.04)
    ref = carve_frame(rig, sils, p)
    as_u8 = {n: m.astype(np.uint8) * 255 for n, m in sils.items()}
    strided = {n: np.repeat(m, 2, axis=1)[:, ::2] for n, m in sils.items()}
    for masks in (as_u8, strided):
        res = carve_frame(rig, masks, p)
        np.testing.assert_array_equal(res.grid.occupancy, ref.grid.occupancy)


def test_strong_lens_is_exact_and_still_decided_coarsely(scene_tools):
    # a lens like the real seated capture's: mild at the centre, wild far out
    dist = (-0.37, 0.2, 0.0005, -0.0003, -0.07)
    rig = Rig(tuple(
        scene_tools.look_at(f"w{i}", (2.2 * np.cos(a), 2.2 * np.sin(a), 0.6), (0, 0, 0), f=200.0,
                            size=(240, 180), dist=dist)
        for i, a in enumerate(np.linspace(0, 2 * np.pi, 5, endpoint=False))
    ))
    sils = {c.name: scene_tools.ellipsoid_silhouette(c, scene_tools.MANNEQUIN) for c in rig}
    origin, shape = grid_for_bounds(compute_bounds(rig, sils, 0.05), 0.02)
    stats = {}
    octree = carve_octree(rig, sils, origin, 0.02, shape, stats=stats)
    np.testing.assert_array_equal(octree, carve_dense(rig, sils, origin, 0.02, shape))
    assert octree.sum() > 1000
    # most of the grid is settled above the voxel level (the radial lens bound at work)
    assert stats["tests_per_level"][0] < 0.3 * np.prod(shape) * len(rig), stats
