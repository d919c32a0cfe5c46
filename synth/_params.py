"""The synth stage's one parameters dataclass: every default lives here."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["SynthParams", "DEFAULTS"]


@dataclass(frozen=True)
class SynthParams:
    """Defaults of the synth stage (rig, rendering, capture).

    The functions of :mod:`synth` and the ``eigenbody synth`` command read their
    defaults from :data:`DEFAULTS`; nothing else writes a default value.

    Attributes
    ----------
    n_cameras : int
        Cameras in a generated rig.
    width, height : int
        Image size in pixels.
    fov_deg : float
        Horizontal field of view of generated cameras, degrees.
    radius_m : float
        Distance of ring cameras from the look-at point's vertical axis, metres.
    camera_height_m : float
        Height of the (middle) ring of cameras above the floor, metres.
    look_at_m : tuple of 3 float
        World point the cameras aim at, metres (about a standing adult's hips; the rig frames reaching arms).
    ring_spacing_m : float
        Vertical spacing between rings when ``rings > 1``, metres.
    dome_elevation_deg : tuple of 2 float
        Lowest and highest camera elevation of a dome rig, degrees.
    pose : str
        Library pose used when none is given.
    frames : int
        Frames in a synthesized capture.
    seed : int
        Seed of every random choice (subject, random pose, noise, perturbation).
    mesh_segments : int
        Segments around each solid's mesh (rendering accuracy vs speed).
    distortion_supersample : float
        A camera with lens distortion is rendered through an undistorted
        virtual camera with this many times its focal length, then resampled
        (nearest neighbour): 2 keeps the resampling error under a quarter pixel.
    max_virtual_scale : float
        Largest size of that virtual image, per axis, in multiples of the
        camera's image size (the focal length is reduced to fit).
    """

    n_cameras: int = 8
    width: int = 640
    height: int = 480
    fov_deg: float = 60.0
    radius_m: float = 3.6
    camera_height_m: float = 1.5
    look_at_m: tuple[float, float, float] = (0.0, 0.0, 1.05)
    ring_spacing_m: float = 0.8
    dome_elevation_deg: tuple[float, float] = (10.0, 60.0)
    pose: str = "t_pose"
    frames: int = 1
    seed: int = 0
    mesh_segments: int = 32
    distortion_supersample: float = 2.0
    max_virtual_scale: float = 4.0


DEFAULTS = SynthParams()
