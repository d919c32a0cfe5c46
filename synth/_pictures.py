"""Pictures to look at: a gallery of posed mannequins, a capture's silhouettes and labels (PNG)."""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np

from capture import PARTS, Capture, EigenbodyError

from ._body import pose_body
from ._pose import POSE_CLASS, POSES, Pose
from ._render import PART_COLORS_RGB, render_shaded
from ._rig import rig_from_positions
from ._subject import Subject, default_subject

__all__ = ["save_pose_gallery", "save_capture_preview"]


def _figure(n: int, cols: int, tile_w_in: float, tile_h_in: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    rows = int(np.ceil(n / cols))
    fig = Figure(figsize=(cols * tile_w_in, rows * tile_h_in), dpi=100)
    FigureCanvasAgg(fig)
    axes = [fig.add_subplot(rows, cols, i + 1) for i in range(rows * cols)]
    for ax in axes:
        ax.set_axis_off()
    return fig, axes


def save_pose_gallery(path: str | os.PathLike, poses: Sequence[str | Pose] | None = None,
                      subject: Subject | None = None, cols: int = 5,
                      size: tuple[int, int] = (240, 320)) -> str:
    """Shaded renders of poses (default: the whole library) in a grid, as a PNG.

    Parameters
    ----------
    path : path
        PNG file to write.
    poses : sequence of pose names or Pose, optional
    subject : Subject, optional
        Default: the average adult.
    cols : int
        Tiles per row.
    size : (width, height)
        Pixels per tile.

    Returns
    -------
    str
        The path written.
    """
    subject = subject or default_subject()
    poses = list(POSES) if poses is None else list(poses)
    if not poses:
        raise EigenbodyError("save_pose_gallery: no poses given")
    w, h = size
    # A front-left three-quarter view from eye height, framing a standing adult.
    scale = subject.stature_m / 1.75
    cam = rig_from_positions([[-1.3 * scale, 2.4 * scale, 1.4 * scale]], w, h, fov_deg=50.0,
                             look_at_m=(0.0, 0.0, 0.85 * scale))
    fig, axes = _figure(len(poses), cols, w / 100, h / 100 + 0.25)
    for ax, p in zip(axes, poses, strict=False):
        body = pose_body(subject, p)
        img = render_shaded(body, cam)["cam00"][..., ::-1]
        ax.imshow(img)
        name = body.pose.name
        ax.set_title(f"{name} ({POSE_CLASS.get(name, 'custom')})", fontsize=8)
    fig.suptitle(f"synth poses: {subject.kind}, {subject.stature_m:.2f} m, girth {subject.girth:.2f}",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(os.fspath(path))
    return os.fspath(path)


def save_capture_preview(capture: Capture, path: str | os.PathLike, frame: int | str = 0) -> str:
    """One frame of a capture: each camera's silhouette, and its truth labels when present.

    Label images (``truth["arrays"]["labels_<camera>"]``) are drawn in
    :data:`synth.PART_COLORS_RGB` with a legend; the silhouettes in white on black.
    """
    f = capture.frame(frame)
    arrays = (f.truth or {}).get("arrays", {}) if f.truth else {}
    names = capture.rig.names
    has_labels = all(f"labels_{n}" in arrays for n in names)
    cols = min(len(names), 4)
    rows_per = 2 if has_labels else 1
    cam0 = capture.rig[0]
    tile_w, tile_h = 3.0, 3.0 * cam0.height / cam0.width + 0.3
    n_rows = int(np.ceil(len(names) / cols)) * rows_per
    fig, axes = _figure(n_rows * cols, cols, tile_w, tile_h)
    for k, n in enumerate(names):
        r, c = divmod(k, cols)
        ax = axes[(r * rows_per) * cols + c]
        ax.imshow(f.silhouettes[n], cmap="gray", vmin=0, vmax=1, interpolation="nearest")
        ax.set_title(f"{n} silhouette", fontsize=8)
        if has_labels:
            ax = axes[(r * rows_per + 1) * cols + c]
            ax.imshow(PART_COLORS_RGB[arrays[f"labels_{n}"]], interpolation="nearest")
            ax.set_title(f"{n} part labels", fontsize=8)
    if has_labels:
        from matplotlib.patches import Patch

        handles = [Patch(color=PART_COLORS_RGB[i + 1] / 255.0, label=p) for i, p in enumerate(PARTS)]
        fig.legend(handles=handles, loc="lower center", ncol=len(PARTS), fontsize=8, frameon=False)
    meta = dict(capture.metadata).get("synth", {})
    pose = (f.truth or {}).get("pose", {}).get("name", "?") if f.truth else "?"
    noise = {k: v for k, v in meta.get("noise", {}).items()
             if k in ("erode_px", "dilate_px", "holes", "speckle", "corrupt", "drop") and v}
    fig.suptitle(f"frame {f.frame_id}: pose {pose}" + (f", noise {noise}" if noise else ""), fontsize=8)
    fig.tight_layout(rect=(0, 0.05 if has_labels else 0, 1, 1))
    fig.savefig(os.fspath(path))
    return os.fspath(path)
