"""Rendering silhouettes and part-label images with pyrender (OSMesa on the CPU).

pyrender and OpenGL are imported lazily, with ``PYOPENGL_PLATFORM=osmesa``
unless the environment chose a platform already. One offscreen renderer is
kept per image size and reused.

Agreement with ``capture.Camera.project``: the OpenGL projection is built from
the full ``K`` (skew included) with the principal point shifted by half a pixel,
because OpenGL puts pixel centres at half-integers and OpenCV at integers. A
camera with lens distortion is rendered through a wider, undistorted virtual
camera and remapped (nearest neighbour) with OpenCV through
``Camera.undistort_pixels``, so every output pixel shows what its distorted ray sees.
"""

from __future__ import annotations

import os
from collections.abc import Iterable

import numpy as np

from capture import Camera, EigenbodyError, Rig

from ._params import DEFAULTS

__all__ = ["render", "render_solids", "render_shaded", "close_renderers", "PART_COLORS_RGB"]

_ZNEAR_M, _ZFAR_M = 0.02, 200.0
_RENDERERS: dict[tuple[int, int], object] = {}
_MAP_CACHE: dict[tuple, tuple] = {}
_MAX_MAPS = 16  # remap tables: 10 MB each at 1280x960

#: Display colours of the parts (RGB, 0-255), index = part id (0 = background).
PART_COLORS_RGB = np.array(
    [[0, 0, 0], [200, 170, 140], [235, 200, 120], [90, 160, 230], [230, 100, 90],
     [110, 190, 120], [190, 120, 210]], dtype=np.uint8)


def _pyrender():
    os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
    try:
        import pyrender
    except Exception as exc:  # ImportError, or OpenGL failing to find OSMesa
        raise EigenbodyError(
            "synth rendering needs pyrender with an OpenGL platform (OSMesa: apt install "
            f"libosmesa6; PYOPENGL_PLATFORM={os.environ.get('PYOPENGL_PLATFORM')}): {exc}"
        ) from exc
    return pyrender


def _renderer(width: int, height: int):
    key = (int(width), int(height))
    r = _RENDERERS.get(key)
    if r is None:
        pyrender = _pyrender()
        r = pyrender.OffscreenRenderer(key[0], key[1])
        _RENDERERS[key] = r
    return r


def close_renderers() -> None:
    """Release the cached offscreen renderers (they are recreated on demand)."""
    for r in _RENDERERS.values():
        try:
            r.delete()
        except Exception:  # already gone with its context; nothing to release
            pass
    _RENDERERS.clear()


def _gl_camera_class():
    pyrender = _pyrender()

    class _OpenCVCamera(pyrender.Camera):
        """Pinhole camera from an OpenCV K, pixel centres shifted to OpenGL's."""

        def __init__(self, K):
            super().__init__(znear=_ZNEAR_M, zfar=_ZFAR_M)
            self.K = np.asarray(K, dtype=np.float64)

        def get_projection_matrix(self, width=None, height=None):
            fx, s, cx = self.K[0]
            fy, cy = self.K[1, 1], self.K[1, 2]
            cx, cy = cx + 0.5, cy + 0.5
            n, f = self.znear, self.zfar
            P = np.zeros((4, 4))
            P[0, 0] = 2.0 * fx / width
            P[0, 1] = -2.0 * s / width
            P[0, 2] = 1.0 - 2.0 * cx / width
            P[1, 1] = 2.0 * fy / height
            P[1, 2] = 2.0 * cy / height - 1.0
            P[2, 2] = (f + n) / (n - f)
            P[2, 3] = 2.0 * f * n / (n - f)
            P[3, 2] = -1.0
            return P

    return _OpenCVCamera


def _gl_pose(world_from_camera: np.ndarray) -> np.ndarray:
    return world_from_camera @ np.diag([1.0, -1.0, -1.0, 1.0])


def _virtual_view(cam: Camera):
    """(K_virtual, width_v, height_v, map_x, map_y) to render a distorted camera."""
    key = (cam.K.tobytes(), cam.dist.tobytes(), cam.width, cam.height)
    hit = _MAP_CACHE.get(key)
    if hit is not None:
        return hit
    u, v = np.meshgrid(np.arange(cam.width, dtype=np.float64), np.arange(cam.height, dtype=np.float64))
    xy = cam.undistort_pixels(np.stack([u.ravel(), v.ravel()], axis=1))
    fx, fy = cam.K[0, 0] * DEFAULTS.distortion_supersample, cam.K[1, 1] * DEFAULTS.distortion_supersample
    pu, pv = fx * xy[:, 0], fy * xy[:, 1]
    span_u = pu.max() - pu.min() + 4.0
    span_v = pv.max() - pv.min() + 4.0
    shrink = min(1.0, DEFAULTS.max_virtual_scale * cam.width / span_u,
                 DEFAULTS.max_virtual_scale * cam.height / span_v)
    fxv, fyv = fx * shrink, fy * shrink
    cxv = -pu.min() * shrink + 2.0
    cyv = -pv.min() * shrink + 2.0
    wv = int(np.ceil(span_u * shrink)) + 1
    hv = int(np.ceil(span_v * shrink)) + 1
    Kv = np.array([[fxv, 0.0, cxv], [0.0, fyv, cyv], [0.0, 0.0, 1.0]])
    map_x = (fxv * xy[:, 0] + cxv).reshape(cam.height, cam.width).astype(np.float32)
    map_y = (fyv * xy[:, 1] + cyv).reshape(cam.height, cam.width).astype(np.float32)
    out = (Kv, wv, hv, map_x, map_y)
    if len(_MAP_CACHE) >= _MAX_MAPS:
        _MAP_CACHE.pop(next(iter(_MAP_CACHE)))
    _MAP_CACHE[key] = out
    return out


def _part_meshes(solids: Iterable, n_around: int, normals: bool = False):
    """pyrender meshes, one per part id present: {part_id: pyrender.Mesh}."""
    pyrender = _pyrender()
    by_part: dict[int, list] = {}
    for s in solids:
        by_part.setdefault(int(s.part_id), []).append(s.mesh(n_around=n_around, n_cap=max(4, n_around // 4)))
    meshes = {}
    for pid, parts in sorted(by_part.items()):
        verts, faces, off = [], [], 0
        for v, f in parts:
            verts.append(v)
            faces.append(f + off)
            off += v.shape[0]
        verts, faces = np.vstack(verts), np.vstack(faces)
        nrm = None
        if normals:
            import trimesh

            nrm = trimesh.Trimesh(verts, faces, process=False).vertex_normals.astype(np.float32)
        prim = pyrender.Primitive(positions=verts.astype(np.float32), normals=nrm,
                                  indices=faces.astype(np.uint32), mode=4,
                                  material=pyrender.MetallicRoughnessMaterial(
                                      baseColorFactor=[*(PART_COLORS_RGB[pid] / 255.0), 1.0],
                                      metallicFactor=0.0, roughnessFactor=0.8))
        meshes[pid] = pyrender.Mesh([prim])
    return meshes


def _check_rig(rig) -> Rig:
    if isinstance(rig, Camera):
        return Rig((rig,))
    if not isinstance(rig, Rig):
        raise EigenbodyError(f"render: rig must be a capture.Rig or Camera, got {type(rig).__name__}")
    return rig


def render_solids(solids: Iterable, rig: Rig | Camera, labels: bool = True,
                  n_around: int = DEFAULTS.mesh_segments):
    """Render solids (anything with ``.mesh()`` and ``.part_id``) from every camera.

    Parameters
    ----------
    solids : iterable of RoundCone / Ellipsoid
        World metres.
    rig : capture.Rig or capture.Camera
    labels : bool
        Also return part-label images.
    n_around : int
        Mesh segments around each solid.

    Returns
    -------
    silhouettes : dict camera name -> (height, width) bool
    label_images : dict camera name -> (height, width) uint8
        Part id per pixel, 0 = background (empty dict if ``labels`` is False).
        ``label_images[c] > 0`` equals ``silhouettes[c]`` exactly.
    """
    import cv2

    pyrender = _pyrender()
    rig = _check_rig(rig)
    solids = list(solids)
    meshes = _part_meshes(solids, n_around)
    scene = pyrender.Scene(bg_color=[0.0, 0.0, 0.0, 0.0], ambient_light=[1.0, 1.0, 1.0])
    seg = {}
    for pid, mesh in meshes.items():
        node = scene.add(mesh)
        seg[node] = (pid, pid, pid)
    cam_cls = _gl_camera_class()
    sil, lab = {}, {}
    cam_node = None
    for cam in rig:
        if cam.has_distortion:
            Kv, wv, hv, map_x, map_y = _virtual_view(cam)
        else:
            Kv, wv, hv, map_x, map_y = cam.K, cam.width, cam.height, None, None
        if cam_node is not None:
            scene.remove_node(cam_node)
        cam_node = scene.add(cam_cls(Kv), pose=_gl_pose(cam.world_from_camera))
        r = _renderer(wv, hv)
        if labels:
            color, _ = r.render(scene, flags=pyrender.RenderFlags.SEG, seg_node_map=seg)
            img = np.ascontiguousarray(color[..., 0])
        else:
            depth = r.render(scene, flags=pyrender.RenderFlags.DEPTH_ONLY)
            img = (depth > 0).astype(np.uint8)
        if map_x is not None:
            img = cv2.remap(img, map_x, map_y, interpolation=cv2.INTER_NEAREST,
                            borderMode=cv2.BORDER_CONSTANT, borderValue=0)
        sil[cam.name] = img > 0
        if labels:
            lab[cam.name] = img.astype(np.uint8)
    return sil, lab


def render(body, rig: Rig | Camera, labels: bool = True):
    """Silhouettes and part-label images of a body seen by a rig.

    Parameters
    ----------
    body : synth.Body
    rig : capture.Rig (or a single capture.Camera)
    labels : bool
        Also return the per-part label images (a segmentation render).

    Returns
    -------
    silhouettes : dict camera name -> (height, width) bool
    label_images : dict camera name -> (height, width) uint8
        Ids of ``capture.PART_IDS``, 0 = background; ``> 0`` exactly where the silhouette is.
    """
    if not hasattr(body, "solids"):
        raise EigenbodyError(f"render: body must be a synth.Body, got {type(body).__name__}")
    return render_solids(body.solids, rig, labels=labels)


def render_shaded(body, rig: Rig | Camera, n_around: int = DEFAULTS.mesh_segments) -> dict[str, np.ndarray]:
    """Shaded colour pictures of a body, parts in :data:`PART_COLORS_RGB`, for looking at.

    Returns
    -------
    dict camera name -> (height, width, 3) uint8 BGR (OpenCV order)
        Distortion is ignored (pinhole view).
    """
    pyrender = _pyrender()
    rig = _check_rig(rig)
    meshes = _part_meshes(body.solids, n_around, normals=True)
    scene = pyrender.Scene(bg_color=[1.0, 1.0, 1.0, 1.0], ambient_light=[0.15, 0.15, 0.15])
    for mesh in meshes.values():
        scene.add(mesh)
    cam_cls = _gl_camera_class()
    out = {}
    for cam in rig:
        pose = _gl_pose(cam.world_from_camera)
        cam_node = scene.add(cam_cls(cam.K), pose=pose)
        light = scene.add(pyrender.DirectionalLight(color=np.ones(3), intensity=2.0), pose=pose)
        color, _ = _renderer(cam.width, cam.height).render(scene)
        out[cam.name] = np.ascontiguousarray(color[..., ::-1])
        scene.remove_node(cam_node)
        scene.remove_node(light)
    return out
