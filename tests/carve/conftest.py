"""Shared test scenes for carve: rigs of cameras and exact silhouettes of ellipsoids.

Silhouettes are built here by ray casting (Camera.backproject), not with synth, so
the truth is exact by construction.
"""

import numpy as np
import pytest

from capture import Camera, Rig


def look_at(name, centre, target=(0.0, 0.0, 0.0), f=300.0, size=(320, 240), dist=(), up=(0, 0, 1.0)):
    """A camera at ``centre`` looking at ``target`` (world +z up), principal point at the image centre."""
    w, h = size
    centre = np.asarray(centre, float)
    z = np.asarray(target, float) - centre
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-9:
        x = np.cross(z, [1.0, 0, 0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.stack([x, y, z])
    K = [[f, 0, (w - 1) / 2], [0, f, (h - 1) / 2], [0, 0, 1]]
    return Camera(name, K, list(dist), w, h, R, -R @ centre)


def ring_rig(n_per_ring=6, radius=3.0, heights=(-1.2, 1.5), target=(0, 0, 0), **kw):
    """Cameras on horizontal rings around ``target``, the second ring turned by half a step."""
    cams = []
    for r, hgt in enumerate(heights):
        for i in range(n_per_ring):
            a = 2 * np.pi * (i + 0.5 * r) / n_per_ring
            c = np.asarray(target, float) + [radius * np.cos(a), radius * np.sin(a), hgt]
            cams.append(look_at(f"cam{len(cams):02d}", c, target, **kw))
    return Rig(tuple(cams))


def pixel_rays(cam):
    h, w = cam.height, cam.width
    vv, uu = np.mgrid[0:h, 0:w]
    return cam.backproject(np.stack([uu.ravel(), vv.ravel()], 1).astype(float))


def ellipsoid_silhouette(cam, ellipsoids, rays=None):
    """(h, w) bool: pixels whose centre ray meets any ellipsoid ``(centre (3,), semi-axes (3,))``."""
    o, d = pixel_rays(cam) if rays is None else rays
    m = np.zeros(o.shape[0], bool)
    for c, ax in ellipsoids:
        c, ax = np.asarray(c, float), np.asarray(ax, float)
        oo, dd = (o - c) / ax, d / ax
        a = (dd * dd).sum(1)
        b = 2 * (oo * dd).sum(1)
        cc = (oo * oo).sum(1) - 1
        disc = b * b - 4 * a * cc
        m |= (disc >= 0) & (-b + np.sqrt(np.maximum(disc, 0)) > 0)
    return m.reshape(cam.height, cam.width)


def sphere_silhouette_conservative(cam, centre, radius):
    """(h, w) bool: pixels whose square can see the sphere.

    A pixel is on when the angle between its centre ray and the direction to the
    sphere's centre is at most the sphere's angular radius plus the angular
    half-diagonal of a pixel (0.7072 / f for a pinhole camera). Then every point
    of the sphere projects into an "on" pixel, so the visual hull holds every
    voxel centre inside the sphere.
    """
    o, d = pixel_rays(cam)
    to_c = np.asarray(centre, float) - cam.center_world
    dist = np.linalg.norm(to_c)
    cosang = np.clip(d @ (to_c / dist), -1, 1)
    ang = np.arccos(cosang)
    limit = np.arcsin(radius / dist) + 0.7072 / min(cam.K[0, 0], cam.K[1, 1])
    return (ang <= limit).reshape(cam.height, cam.width)


MANNEQUIN = (  # (centre, semi-axes) in metres: one connected body
    ((0.0, 0.0, 0.10), (0.17, 0.11, 0.32)),  # trunk
    ((0.0, 0.0, 0.52), (0.10, 0.10, 0.12)),  # head
    ((0.38, 0.0, 0.25), (0.26, 0.05, 0.05)),  # right arm, horizontal
    ((-0.20, 0.0, 0.02), (0.05, 0.05, 0.26)),  # left arm, down
    ((-0.09, 0.0, -0.45), (0.07, 0.07, 0.42)),  # legs
    ((0.09, 0.0, -0.45), (0.07, 0.07, 0.42)),
)


@pytest.fixture(scope="session")
def scene_tools():
    """The helpers above, for test modules (conftest modules cannot be imported)."""

    class Tools:
        pass

    t = Tools()
    t.look_at = look_at
    t.ring_rig = ring_rig
    t.pixel_rays = pixel_rays
    t.ellipsoid_silhouette = ellipsoid_silhouette
    t.sphere_silhouette_conservative = sphere_silhouette_conservative
    t.MANNEQUIN = MANNEQUIN
    return t
