"""Calibration readers and writers: round trips, conversions, decomposition, detection."""

import numpy as np
import pytest

from capture import Camera, EigenbodyError, Rig
from capture.formats import (
    decompose_projection,
    detect_calibration_format,
    infer_up_file,
    read_calibration,
    read_camera_xml,
    read_colmap,
    read_easymocap,
    read_middlebury_par,
    read_projection_matrices,
    read_thu_calib,
    rotation_up_to_z,
    write_camera_xml,
    write_colmap,
    write_easymocap,
    write_middlebury_par,
    write_projection_matrices,
    write_thu_calib,
)
from capture.formats._common import RawCamera


def look_at(centre, target=(0.0, 0.0, 1.0), up=(0.0, 0.0, 1.0)):
    """R, t (camera_from_world, OpenCV axes) of a camera at centre looking at target."""
    c = np.asarray(centre, float)
    z = np.asarray(target, float) - c
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.stack([x, y, z])
    return R, -R @ c


def ring_rig(n=4, dist=None, skew=0.0, size=(640, 480), radius=3.0, height=1.5):
    """n cameras on a ring looking at (0, 0, 1); dist in None, 'radial', 'opencv', 'five'."""
    coeffs = {None: [], "radial": [-0.1, 0.02, 0.0, 0.0], "opencv": [-0.1, 0.02, 0.001, -0.0005],
              "five": [-0.1, 0.02, 0.001, -0.0005, 0.003]}[dist]
    cams = []
    for i in range(n):
        a = 2 * np.pi * i / n + 0.1
        R, t = look_at([radius * np.cos(a), radius * np.sin(a), height + 0.1 * i])
        fx = 500.0 + 10 * i
        fy = fx if dist == "radial" else fx + 3
        K = [[fx, skew, 320.0 + i], [0, fy, 240.0 - i], [0, 0, 1]]
        d = [c * (1 + 0.1 * i) for c in coeffs]
        cams.append(Camera(f"cam{i}", K, d, size[0], size[1], R, t))
    return Rig(tuple(cams))


def assert_same_rig(a, b, atol=1e-9, dist=True):
    assert a.names == b.names
    for ca, cb in zip(a, b, strict=True):
        np.testing.assert_allclose(ca.K, cb.K, atol=atol * 1000)
        np.testing.assert_allclose(ca.R, cb.R, atol=atol)
        np.testing.assert_allclose(ca.t, cb.t, atol=atol)
        if dist:
            np.testing.assert_allclose(np.trim_zeros(ca.dist, "b"), np.trim_zeros(cb.dist, "b"), atol=atol)
        assert (ca.width, ca.height) == (cb.width, cb.height)


# ------------------------------------------------------------------ COLMAP
@pytest.mark.parametrize("binary", [False, True])
@pytest.mark.parametrize("dist", [None, "radial", "opencv"])
def test_colmap_round_trip(tmp_path, binary, dist):
    rig = ring_rig(dist=dist)
    write_colmap(tmp_path / "model", rig, binary=binary)
    assert (tmp_path / "model" / ("cameras.bin" if binary else "cameras.txt")).is_file()
    back = read_colmap(tmp_path / "model", up="+z")
    assert_same_rig(rig, back.rig)
    assert back.format == "colmap"
    assert detect_calibration_format(tmp_path / "model")[0] == "colmap"


def test_colmap_models_and_pixel_centre_against_pycolmap(tmp_path):
    """SIMPLE_RADIAL / RADIAL / OPENCV / PINHOLE: our projection = COLMAP's minus half a pixel."""
    import pycolmap

    rec = pycolmap.Reconstruction()
    models = {
        "SIMPLE_RADIAL": [510.0, 320.5, 240.5, -0.08],
        "RADIAL": [505.0, 321.0, 239.0, -0.1, 0.03],
        "OPENCV": [500.0, 502.0, 318.0, 242.0, -0.1, 0.02, 0.001, -0.002],
        "PINHOLE": [480.0, 490.0, 330.0, 250.0],
    }
    rng = np.random.default_rng(0)
    for i, (model, params) in enumerate(models.items(), start=1):
        cam = pycolmap.Camera(model=model, width=640, height=480, params=params, camera_id=i)
        rec.add_camera_with_trivial_rig(cam)
        R, t = look_at([3 * np.cos(i), 3 * np.sin(i), 1.2])
        rec.add_image_with_trivial_frame(
            pycolmap.Image(name=f"v{i}.jpg", camera_id=i, image_id=i),
            pycolmap.Rigid3d(pycolmap.Rotation3d(R), t),
        )
    rec.write_text(str(tmp_path))
    cal = read_colmap(tmp_path, up="+z")
    assert cal.image_names == {f"v{i}": f"v{i}.jpg" for i in range(1, 5)}
    pts = rng.uniform(-0.4, 0.4, (50, 3)) + [0, 0, 1.0]
    for i, cam in enumerate(cal.rig, start=1):
        pc = cam.to_camera(pts)
        theirs = rec.cameras[i].img_from_cam(pc)
        np.testing.assert_allclose(cam.project(pts), np.asarray(theirs) - 0.5, atol=1e-6)


def test_colmap_writer_refuses_skew(tmp_path):
    with pytest.raises(EigenbodyError, match="skew"):
        write_colmap(tmp_path / "m", ring_rig(skew=0.5))


# ------------------------------------------------------------------ EasyMocap
def test_easymocap_round_trip(tmp_path):
    rig = ring_rig(dist="five")
    write_easymocap(tmp_path / "calib", rig)
    text = (tmp_path / "calib" / "intri.yml").read_text()
    assert "names" in text and "K_cam0" in text
    back = read_easymocap(tmp_path / "calib")
    assert_same_rig(rig, back.rig)
    assert detect_calibration_format(tmp_path / "calib")[0] == "easymocap"
    assert read_calibration(tmp_path / "calib" / "extri.yml").rig.names == rig.names


def test_easymocap_as_opencv_xml(tmp_path):
    rig = ring_rig(3, dist="opencv")
    write_easymocap(tmp_path / "x", rig, ext=".xml")
    assert (tmp_path / "x" / "intri.xml").read_text().startswith("<?xml")
    assert detect_calibration_format(tmp_path / "x")[0] == "easymocap"
    assert_same_rig(rig, read_calibration(tmp_path / "x").rig)


def test_easymocap_camera_without_extrinsics(tmp_path):
    write_easymocap(tmp_path / "c", ring_rig(3))
    p = tmp_path / "c" / "extri.yml"
    text = p.read_text()
    start = text.index("R_cam2:")
    p.write_text(text[:start])
    with pytest.raises(EigenbodyError, match=r"extri\.yml.*cam2"):
        read_easymocap(tmp_path / "c")


# ------------------------------------------------------------------ config.xml
def test_camera_xml_millimetres_and_minus_z_up(tmp_path):
    """Cameras written in a -z-up millimetre world read back as our +z-up metre rig."""
    rig = ring_rig(dist="five")
    A = np.diag([1.0, -1.0, -1.0])  # file_from_world (a half turn about x)
    file_cams = [Camera(c.name, c.K, c.dist, c.width, c.height, c.R @ A, 1000.0 * c.t) for c in rig]
    write_camera_xml(tmp_path / "set", Rig(tuple(file_cams)))
    cal = read_camera_xml(tmp_path / "set")  # format defaults: mm, -z up
    assert cal.scale_to_m == pytest.approx(0.001)
    np.testing.assert_allclose(cal.world_from_file, A)
    assert_same_rig(rig, cal.rig, atol=1e-9)
    for cam in cal.rig:
        assert np.linalg.det(cam.R) == pytest.approx(1.0)
        assert cam.center_world[2] > 1.0  # cameras above the floor
    assert detect_calibration_format(tmp_path / "set")[0] == "camera-xml"


def test_camera_xml_reads_uu_style_entries(tmp_path):
    """The uu-4cam-seated files: float CameraMatrix, Rotation (Rodrigues), Translation in mm."""
    d = tmp_path / "cam1"
    d.mkdir()
    (d / "config.xml").write_text(
        '<?xml version="1.0"?>\n<opencv_storage>\n'
        '<CameraMatrix type_id="opencv-matrix"><rows>3</rows><cols>3</cols><dt>f</dt>'
        "<data>500. 0. 320. 0. 500. 240. 0. 0. 1.</data></CameraMatrix>\n"
        '<DistortionCoeffs type_id="opencv-matrix"><rows>1</rows><cols>5</cols><dt>f</dt>'
        "<data>-0.1 0.02 0. 0. 0.</data></DistortionCoeffs>\n"
        '<RotationValues type_id="opencv-matrix"><rows>3</rows><cols>1</cols><dt>d</dt>'
        "<data>0. 0. 0.</data></RotationValues>\n"
        '<TranslationValues type_id="opencv-matrix"><rows>3</rows><cols>1</cols><dt>d</dt>'
        "<data>0. 0. 4000.</data></TranslationValues>\n</opencv_storage>\n"
    )
    cal = read_camera_xml(tmp_path, image_sizes=(640, 480))
    cam = cal.rig["cam1"]
    # file camera looks along file +z = world down, from 4 m: centre (0, 0, -4000 mm) file
    np.testing.assert_allclose(cam.center_world, [0, 0, 4.0], atol=1e-12)
    np.testing.assert_allclose(cam.R[2], [0, 0, -1.0], atol=1e-12)


# ------------------------------------------------------------------ Middlebury
def test_middlebury_round_trip_and_format(tmp_path):
    rig = ring_rig(radius=0.6, height=0.3)
    write_middlebury_par(tmp_path / "obj_par.txt", rig)
    lines = (tmp_path / "obj_par.txt").read_text().splitlines()
    assert lines[0] == "4" and lines[1].split()[0] == "cam0.png" and len(lines[1].split()) == 22
    back = read_middlebury_par(tmp_path / "obj_par.txt", up="+z", image_sizes=(640, 480))
    assert_same_rig(rig, back.rig)
    assert back.image_names["cam2"] == "cam2.png"


def test_middlebury_count_mismatch_names_file(tmp_path):
    write_middlebury_par(tmp_path / "x_par.txt", ring_rig(3))
    p = tmp_path / "x_par.txt"
    p.write_text("\n".join(p.read_text().splitlines()[:-1]) + "\n")
    with pytest.raises(EigenbodyError, match=r"x_par\.txt.*3 views but 2"):
        read_middlebury_par(p, image_sizes=(640, 480))


# ------------------------------------------------------------------ 3x4 P
def test_decompose_projection_recovers_k_r_t():
    rng = np.random.default_rng(0)
    for _ in range(20):
        R, t = look_at(rng.normal(size=3) * 3 + [0, 0, 3], target=rng.normal(size=3) * 0.2)
        K = np.array([[rng.uniform(300, 900), rng.uniform(-2, 2), rng.uniform(200, 400)],
                      [0, rng.uniform(300, 900), rng.uniform(150, 300)], [0, 0, 1]])
        P = rng.choice([-1, 1]) * rng.uniform(0.01, 100) * K @ np.hstack([R, t[:, None]])
        K2, R2, t2 = decompose_projection(P)
        np.testing.assert_allclose(K2, K, rtol=1e-9, atol=1e-7)
        np.testing.assert_allclose(R2, R, atol=1e-9)
        np.testing.assert_allclose(t2, t, atol=1e-9)
        assert np.linalg.det(R2) == pytest.approx(1.0)


def test_decompose_rejects_singular():
    with pytest.raises(EigenbodyError, match="singular"):
        decompose_projection(np.zeros((3, 4)))


def test_projection_files_round_trip(tmp_path):
    rig = ring_rig(skew=0.7)
    write_projection_matrices(tmp_path / "pa", rig)
    assert sorted(p.name for p in (tmp_path / "pa").iterdir()) == [f"cam{i}.pa" for i in range(4)]
    back = read_projection_matrices(tmp_path / "pa", up="+z", image_sizes=(640, 480))
    assert_same_rig(rig, back.rig, atol=1e-8)
    assert detect_calibration_format(tmp_path / "pa")[0] == "projection"


def test_projection_malformed_number_names_file(tmp_path):
    (tmp_path / "v0.pa").write_text("1 0 0 0\n0 1 0 0\n0 0 x 1\n")
    with pytest.raises(EigenbodyError, match=r"v0\.pa.*'x'"):
        read_projection_matrices(tmp_path, image_sizes=(10, 10))
    (tmp_path / "v0.pa").write_text("1 0 0 0\n0 1 0 0\n")
    with pytest.raises(EigenbodyError, match=r"v0\.pa.*12 numbers, found 8"):
        read_projection_matrices(tmp_path, image_sizes=(10, 10))


def test_projection_without_size_says_how_to_give_it(tmp_path):
    write_projection_matrices(tmp_path / "pa", ring_rig(2))
    with pytest.raises(EigenbodyError, match="image_sizes"):
        read_projection_matrices(tmp_path / "pa")


# ------------------------------------------------------------------ THU
def test_thu_round_trip_with_skew_and_decimetres(tmp_path):
    rig = ring_rig(5, dist="radial", skew=-0.8)
    p = tmp_path / "CalibParamsB.txt"
    write_thu_calib(p, rig)
    first = p.read_text().split("\n\n")[0].splitlines()
    assert first[0] == "0" and len(first) == 8 and len(first[4].split()) == 2
    back = read_thu_calib(p, units="m", up="+z", image_sizes=(640, 480))
    assert back.rig.names == [f"cam{i:02d}" for i in range(5)]
    for a, b in zip(rig, back.rig, strict=True):
        np.testing.assert_allclose(a.K, b.K)
        np.testing.assert_allclose(a.R, b.R, atol=1e-12)
        np.testing.assert_allclose(a.t, b.t, atol=1e-12)
    dm = read_thu_calib(p, up="+z", image_sizes=(640, 480))  # format default: decimetres
    assert dm.scale_to_m == pytest.approx(0.1)
    np.testing.assert_allclose(dm.rig[1].center_world, 0.1 * rig[1].center_world, atol=1e-12)
    assert detect_calibration_format(tmp_path)[0] == "thu"


def test_thu_missing_camera_and_bad_number(tmp_path):
    rig = ring_rig(4)
    p = tmp_path / "CalibParamsB.txt"
    write_thu_calib(p, rig)
    blocks = p.read_text().split("\n\n")
    p.write_text("\n\n".join(blocks[:2] + blocks[3:]))
    with pytest.raises(EigenbodyError, match=r"CalibParamsB\.txt.*missing \[2\]"):
        read_thu_calib(p, image_sizes=(640, 480))
    lines = blocks[1].splitlines()
    lines[2] = "0.0\t5O0.0\t240.0"  # a letter O for a zero
    blocks[1] = "\n".join(lines)
    p.write_text("\n\n".join(blocks))
    with pytest.raises(EigenbodyError, match=r"CalibParamsB\.txt: line 12 \(K row\).*'5O0\.0'"):
        read_thu_calib(p, image_sizes=(640, 480))


# ------------------------------------------------------------------ up axis and units
def test_rotation_up_to_z_is_proper():
    rng = np.random.default_rng(0)
    for up in [*rng.normal(size=(10, 3)), [0, 0, -1.0], [0, 0, 1.0], [0, -1.0, 0]]:
        A = rotation_up_to_z(up)
        np.testing.assert_allclose(A @ (np.asarray(up) / np.linalg.norm(up)), [0, 0, 1], atol=1e-12)
        np.testing.assert_allclose(A @ A.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(A) == pytest.approx(1.0)


def _raw(rig, A):
    return [RawCamera(c.name, c.K, c.dist, c.R @ A.T, c.t) for c in rig]


def test_infer_up_from_down_axes_in_a_rotated_world():
    from scipy.spatial.transform import Rotation

    rig = ring_rig(8)
    A = Rotation.from_rotvec([0.7, -0.4, 1.9]).as_matrix()  # file_from_world
    up, how = infer_up_file(_raw(rig, A))
    np.testing.assert_allclose(up, A @ [0, 0, 1], atol=0.05)
    assert "down axis" in how


def test_infer_up_with_rolled_cameras_on_a_hemisphere():
    rng = np.random.default_rng(0)
    cams = []
    for i in range(12):
        d = rng.normal(size=3)
        d[1] = abs(d[1]) + 0.3  # above the object along file +y
        d /= np.linalg.norm(d)
        R, t = look_at(0.6 * d, target=(0, 0, 0), up=rng.normal(size=3))  # random roll
        cams.append(RawCamera(f"c{i}", np.eye(3), np.zeros(0), R, t))
    up, how = infer_up_file(cams)
    assert up[1] > 0.8 and "target" in how


def test_units_and_up_are_recorded(tmp_path):
    rig = ring_rig(3)
    write_easymocap(tmp_path / "c", rig)
    cal = read_easymocap(tmp_path / "c", units="cm", up="-y")
    assert cal.scale_to_m == pytest.approx(0.01)
    np.testing.assert_allclose(cal.world_from_file @ [0, -1, 0], [0, 0, 1], atol=1e-12)
    meta = cal.metadata()
    assert meta["scale_to_m"] == pytest.approx(0.01) and "declared" in meta["up_how"]
    cal2 = read_easymocap(tmp_path / "c", scale_to_m=0.25, up=[0, 0, 2.0])
    assert cal2.scale_to_m == 0.25
    with pytest.raises(EigenbodyError, match="units must be one of"):
        read_easymocap(tmp_path / "c", units="furlong")
    with pytest.raises(EigenbodyError, match="up axis"):
        read_easymocap(tmp_path / "c", up="sideways")


def test_unknown_format_names_the_path(tmp_path):
    f = tmp_path / "calib.json"
    f.write_text("{}")
    with pytest.raises(EigenbodyError, match=r"calib\.json: unknown calibration format"):
        read_calibration(f)
    with pytest.raises(EigenbodyError, match="no known calibration found"):
        read_calibration(tmp_path)
    with pytest.raises(EigenbodyError, match="unknown calibration format 'bundler'"):
        read_calibration(f, format="bundler")


def test_units_inferred_from_camera_distance(tmp_path):
    rig = ring_rig(4)  # cameras about 3 m from the subject
    mm = Rig(tuple(Camera(c.name, c.K, c.dist, c.width, c.height, c.R, 1000 * c.t) for c in rig))
    write_easymocap(tmp_path / "mm", mm)
    cal = read_easymocap(tmp_path / "mm", units="infer")
    assert cal.scale_to_m == pytest.approx(0.001) and "inferred: mm" in cal.units_how
    assert_same_rig(rig, cal.rig, atol=1e-9)
    far = Rig(tuple(Camera(c.name, c.K, c.dist, c.width, c.height, c.R, 1e6 * c.t) for c in rig))
    write_easymocap(tmp_path / "far", far)
    with pytest.raises(EigenbodyError, match="cannot infer the unit"):
        read_easymocap(tmp_path / "far", units="infer")


def test_decompose_projection_property():
    """For any finite camera and any non-zero scale, K [R|t] from RQ reproduces P."""
    from hypothesis import given, settings
    from hypothesis import strategies as st
    from scipy.spatial.transform import Rotation

    floats = st.floats(-1, 1, allow_nan=False)

    @settings(max_examples=60, deadline=None)
    @given(rv=st.tuples(floats, floats, floats), t=st.tuples(floats, floats, floats),
           f=st.floats(50, 5000), aspect=st.floats(0.5, 2), skew=st.floats(-5, 5),
           c=st.tuples(st.floats(-500, 1500), st.floats(-500, 1500)),
           scale=st.floats(1e-3, 1e3), sign=st.sampled_from([-1.0, 1.0]))
    def check(rv, t, f, aspect, skew, c, scale, sign):
        R = Rotation.from_rotvec(np.array(rv) * 3).as_matrix()
        K = np.array([[f, skew, c[0]], [0, f * aspect, c[1]], [0, 0, 1]])
        P = np.hstack([R, np.array(t)[:, None]])
        P = sign * scale * K @ P
        K2, R2, t2 = decompose_projection(P)
        assert K2[0, 0] > 0 and K2[1, 1] > 0 and np.linalg.det(R2) > 0
        np.testing.assert_allclose(K2 @ np.hstack([R2, t2[:, None]]), P / (sign * scale),
                                   rtol=1e-7, atol=1e-7 * f)

    check()
