import cv2
import numpy as np
import pytest

from capture import Camera, EigenbodyError, Rig


def look_at(center, target=(0, 0, 1.0), up=(0, 0, 1.0)):
    center = np.asarray(center, float)
    z = np.asarray(target, float) - center
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.stack([x, y, z])
    return R, -R @ center


K = np.array([[800.0, 0, 320], [0, 780.0, 240], [0, 0, 1]])


def test_projection_by_hand_no_distortion():
    cam = Camera("c", K, [], 640, 480, np.eye(3), [0, 0, 0])
    pix = cam.project([[0.1, -0.2, 2.0], [0, 0, 1]])
    # u = fx X/Z + cx, v = fy Y/Z + cy
    np.testing.assert_allclose(pix, [[800 * 0.05 + 320, 780 * -0.1 + 240], [320, 240]])


def test_projection_by_hand_with_distortion():
    dist = [0.1, -0.05, 0.001, 0.002, 0.01]
    cam = Camera("c", K, dist, 640, 480, np.eye(3), [0, 0, 0])
    X = np.array([[0.3, 0.2, 1.5]])
    x, y = 0.2, 0.2 / 1.5
    r2 = x * x + y * y
    k1, k2, p1, p2, k3 = dist
    rad = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
    xd = x * rad + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * rad + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    np.testing.assert_allclose(cam.project(X), [[800 * xd + 320, 780 * yd + 240]], rtol=1e-12)


@pytest.mark.parametrize(
    "dist",
    [[], [0.05, -0.02, 0.001, -0.001], [0.1, -0.05, 0.001, 0.002, 0.01],
     [0.1, -0.05, 0.001, 0.002, 0.01, 0.02, 0.001, 0.0005]],
)
def test_projection_matches_opencv(dist):
    rng = np.random.default_rng(0)
    R, t = look_at([2.5, -1.0, 1.5])
    # cv2.projectPoints ignores skew, so compare without it (skew is checked by hand below)
    Kskew = K.copy()
    cam = Camera("c", Kskew, dist, 640, 480, R, t)
    X = rng.uniform([-0.5, -0.5, 0.2], [0.5, 0.5, 1.8], size=(200, 3))
    rvec, _ = cv2.Rodrigues(R)
    ref, _ = cv2.projectPoints(X, rvec, t, Kskew, np.asarray(dist, float))
    np.testing.assert_allclose(cam.project(X), ref.reshape(-1, 2), atol=1e-6)


def test_skew_by_hand():
    Ks = K.copy()
    Ks[0, 1] = 2.5
    cam = Camera("c", Ks, [], 640, 480, np.eye(3), [0, 0, 0])
    np.testing.assert_allclose(cam.project([[0.1, 0.2, 1.0]]), [[80 + 0.5 + 320, 156 + 240]])
    o, d = cam.backproject(cam.project([[0.1, 0.2, 1.0]]))
    np.testing.assert_allclose(d[0] / d[0, 2], [0.1, 0.2, 1.0], atol=1e-12)


def test_backproject_inverts_project():
    rng = np.random.default_rng(1)
    R, t = look_at([0.0, -3.0, 1.2])
    cam = Camera("c", K, [0.08, -0.03, 0.001, 0.0005, 0.0], 640, 480, R, t)
    X = rng.uniform([-0.4, -0.4, 0.5], [0.4, 0.4, 1.6], size=(50, 3))
    origins, dirs = cam.backproject(cam.project(X))
    # the ray from the centre through the pixel passes through X
    v = X - origins
    perp = v - (v * dirs).sum(1, keepdims=True) * dirs
    assert np.abs(perp).max() < 1e-7
    np.testing.assert_allclose(origins[0], cam.center_world)


def test_center_and_P():
    R, t = look_at([1.0, 2.0, 3.0])
    cam = Camera("c", K, [], 640, 480, R, t)
    np.testing.assert_allclose(cam.center_world, [1, 2, 3], atol=1e-12)
    Xh = np.array([0.1, 0.2, 0.9, 1.0])
    x = cam.P @ Xh
    np.testing.assert_allclose(x[:2] / x[2], cam.project(Xh[:3])[0])
    np.testing.assert_allclose(cam.world_from_camera @ cam.camera_from_world, np.eye(4), atol=1e-12)


def test_bad_rotation():
    R = np.eye(3)
    R[0, 1] = 0.1
    with pytest.raises(EigenbodyError, match="camera 'bad'.*orthonormal"):
        Camera("bad", K, [], 640, 480, R, [0, 0, 0])
    with pytest.raises(EigenbodyError, match="determinant"):
        Camera("mirror", K, [], 640, 480, np.diag([1.0, 1.0, -1.0]), [0, 0, 0])


def test_nan_in_K():
    Kn = K.copy()
    Kn[0, 2] = np.nan
    with pytest.raises(EigenbodyError, match="camera 'n'.*K has a non-finite"):
        Camera("n", Kn, [], 640, 480, np.eye(3), [0, 0, 0])


def test_K_checks():
    Kl = K.copy()
    Kl[1, 0] = 3.0
    with pytest.raises(EigenbodyError, match="upper triangular"):
        Camera("l", Kl, [], 640, 480, np.eye(3), [0, 0, 0])
    Kf = K.copy()
    Kf[1, 1] = -10
    with pytest.raises(EigenbodyError, match="positive focal"):
        Camera("f", Kf, [], 640, 480, np.eye(3), [0, 0, 0])


def test_rig_unique_names_and_lookup():
    c = Camera("a", K, [], 640, 480, np.eye(3), [0, 0, 0])
    with pytest.raises(EigenbodyError, match="unique"):
        Rig((c, c))
    rig = Rig((c, c.with_name("b")))
    assert rig["b"].name == "b"
    with pytest.raises(EigenbodyError, match="no camera named 'z'"):
        rig["z"]
