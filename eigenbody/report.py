"""Pictures and tables: labelled voxels, skeleton overlays, suite reports.

All pictures are PNG written with matplotlib's Agg backend.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from capture import PART_IDS, PARTS

__all__ = [
    "PART_COLORS",
    "forward_from_joints",
    "label_colors",
    "plot_labelled_voxels",
    "plot_skeleton_overlay",
    "write_csv",
    "markdown_table",
    "plot_suite",
]

#: RGB in [0, 1] per part id (index 0 = unassigned, grey). Left parts are the
#: darker shade of their pair so that a mirrored labelling is easy to see.
PART_COLORS = np.array(
    [
        [0.70, 0.70, 0.70],  # unassigned
        [0.20, 0.60, 0.25],  # trunk
        [0.95, 0.75, 0.10],  # head
        [0.10, 0.30, 0.80],  # left arm
        [0.40, 0.75, 1.00],  # right arm
        [0.75, 0.10, 0.15],  # left leg
        [1.00, 0.55, 0.45],  # right leg
    ]
)


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def forward_from_joints(joints_world: Mapping[str, np.ndarray]) -> np.ndarray | None:
    """The subject's horizontal forward direction from its hips (or shoulders), or None.

    With +z up and the subject's left at ``left - right``, forward is
    ``left x up`` (facing +y, the left hand is towards -x).
    """
    for a, b in (("left_hip", "right_hip"), ("left_shoulder", "right_shoulder")):
        if a in joints_world and b in joints_world:
            left = np.asarray(joints_world[a], float) - np.asarray(joints_world[b], float)
            fwd = np.cross(left, [0.0, 0.0, 1.0])
            n = np.linalg.norm(fwd[:2])
            if n > 1e-6:
                return np.array([fwd[0] / n, fwd[1] / n, 0.0])
    return None


def label_colors(labels: np.ndarray) -> np.ndarray:
    """(n, 3) float RGB of (n,) uint8 part ids."""
    lab = np.clip(np.asarray(labels, np.int64), 0, len(PART_COLORS) - 1)
    return PART_COLORS[lab]


def _legend(ax, labels_present) -> None:
    from matplotlib.patches import Patch

    handles = [Patch(color=PART_COLORS[0], label="unassigned")] if 0 in labels_present else []
    handles += [
        Patch(color=PART_COLORS[PART_IDS[p]], label=p.replace("_", " "))
        for p in PARTS
        if PART_IDS[p] in labels_present
    ]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=7, frameon=False)


def plot_labelled_voxels(
    points_world: np.ndarray,
    labels: np.ndarray,
    path: str | Path,
    title: str = "",
    voxel_size_m: float = 0.02,
    skeleton_world: Mapping[str, np.ndarray] | None = None,
    forward_world: np.ndarray | None = None,
) -> Path:
    """Labelled voxels from three sides (front, side, top), orthographic.

    Parameters
    ----------
    points_world : (n, 3) float64
        Voxel centres, world frame, metres (+z up).
    labels : (n,) uint8
        Part id per voxel (0 = unassigned, grey).
    path : path
        PNG to write.
    skeleton_world : mapping part -> (s, 3) float64, optional
        Curves drawn on top (black).
    forward_world : (3,) float64, optional
        The subject's forward direction; the "front" view looks against it.
        Default: looking along +y (the view from -y).

    Returns
    -------
    Path of the PNG.
    """
    plt = _plt()
    pts = np.asarray(points_world, np.float64).reshape(-1, 3)
    lab = np.asarray(labels).reshape(-1)
    fwd = np.array([0.0, 1.0, 0.0]) if forward_world is None else np.asarray(forward_world, float)
    fwd = fwd - fwd[2] * np.array([0, 0, 1.0])
    fwd = fwd / (np.linalg.norm(fwd) or 1.0)
    right = np.cross(fwd, [0.0, 0.0, 1.0])  # the subject's right, seen from the front: image left
    up = np.array([0.0, 0.0, 1.0])
    # (horizontal, vertical, depth towards the viewer) per view; h x v = depth, so no
    # view is mirrored
    views = [
        ("front", -right, up, fwd),
        ("side (subject's left)", -fwd, up, -right),
        ("top (front up)", right, fwd, up),
    ]
    fig, axes = plt.subplots(1, 3, figsize=(12, 4.6), dpi=90)
    for ax, (name, h, v, depth) in zip(axes, views, strict=True):
        if len(pts):
            img, extent = _depth_image(pts @ h, pts @ v, pts @ depth, label_colors(lab), voxel_size_m)
            ax.imshow(img, origin="lower", extent=extent, interpolation="nearest")
        for curve in (skeleton_world or {}).values():
            c = np.asarray(curve, float).reshape(-1, 3)
            if len(c):
                ax.plot(c @ h, c @ v, "k-", lw=1.2)
                ax.plot((c @ h)[[0, -1]], (c @ v)[[0, -1]], "k.", ms=4)
        ax.set_title(name, fontsize=9)
        ax.set_aspect("equal")
        ax.tick_params(labelsize=6)
        ax.set_xlabel("m", fontsize=7)
    _legend(axes[-1], set(np.unique(lab).tolist()))
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path)
    plt.close(fig)
    return path


def _depth_image(x, y, depth, rgb, voxel_m):
    """Rasterise voxels seen along ``depth`` into an image, the nearest on top.

    Each voxel is splatted as a square a little larger than itself, so that
    rotated lattices leave no gaps. Returns an (h, w, 4) RGBA
    image (transparent where empty) and its ``extent`` for ``imshow``.
    """
    cell = voxel_m / 2.4  # a voxel covers 3 x 3 cells: 1.25 voxels, no gaps when rotated
    x0, y0 = x.min() - voxel_m, y.min() - voxel_m
    order = np.argsort(depth)  # far first: nearer voxels overwrite
    d = depth[order]
    # shade by depth so that overlapping limbs stay distinguishable
    shade = 0.55 + 0.45 * (d - d.min()) / max(float(np.ptp(d)), 1e-9)
    colour = rgb[order] * shade[:, None]
    c0 = np.floor((x[order] - x0) / cell).astype(np.int64)
    r0 = np.floor((y[order] - y0) / cell).astype(np.int64)
    offs = np.array([(dc, dr) for dc in (-1, 0, 1) for dr in (-1, 0, 1)])
    # one assignment, far to near (the cells of a voxel together): numpy keeps the
    # last write of a repeated index
    cc = (c0[:, None] + offs[None, :, 0]).reshape(-1)
    rr = (r0[:, None] + offs[None, :, 1]).reshape(-1)
    w, h = int(cc.max()) + 2, int(rr.max()) + 2
    img = np.ones((h, w, 4))
    img[..., 3] = 0.0
    img[rr, cc, :3] = np.repeat(colour, len(offs), axis=0)
    img[rr, cc, 3] = 1.0
    return img, (x0, x0 + w * cell, y0, y0 + h * cell)


def plot_skeleton_overlay(
    rig,
    frame,
    skeleton_world: Mapping[str, np.ndarray],
    joints_world: Mapping[str, np.ndarray],
    path: str | Path,
    cameras: Sequence[str] | None = None,
    truth_joints_world: Mapping[str, np.ndarray] | None = None,
    title: str = "",
) -> Path:
    """The skeleton projected onto camera views (image or silhouette underneath).

    Parameters
    ----------
    rig : capture.Rig
    frame : capture.Frame
    skeleton_world : mapping part -> (s, 3) float64, metres
    joints_world : mapping joint -> (3,) float64, metres
    path : path
        PNG to write.
    cameras : sequence of str, optional
        Cameras to draw (default: ``default_overlay_cameras(rig, 2)``).
    truth_joints_world : mapping, optional
        Truth joints, drawn as white crosses.
    """
    plt = _plt()
    names = list(cameras) if cameras else default_overlay_cameras(rig, 2)
    fig, axes = plt.subplots(1, len(names), figsize=(4.0 * len(names), 5.2), dpi=90, squeeze=False)
    for ax, name in zip(axes[0], names, strict=True):
        cam = rig[name]
        img = frame.images.get(name) if frame.images else None
        if img is not None:
            ax.imshow(np.asarray(img)[..., ::-1] if np.asarray(img).ndim == 3 else img, cmap="gray")
        else:
            sil = np.asarray(frame.silhouettes[name], bool)
            ax.imshow(np.where(sil, 0.8, 0.15), cmap="gray", vmin=0, vmax=1)
        for part, curve in skeleton_world.items():
            c = np.asarray(curve, float).reshape(-1, 3)
            if len(c) == 0:
                continue
            uv = cam.project(c)
            pid = PART_IDS.get(part, 0)
            ax.plot(uv[:, 0], uv[:, 1], "-", color=PART_COLORS[pid], lw=2.2)
        if joints_world:
            jn = list(joints_world)
            uv = cam.project(np.stack([np.asarray(joints_world[j], float) for j in jn]))
            ax.plot(uv[:, 0], uv[:, 1], "o", ms=4, mfc="black", mec="white", mew=0.8)
        if truth_joints_world:
            jn = list(truth_joints_world)
            uv = cam.project(np.stack([np.asarray(truth_joints_world[j], float) for j in jn]))
            ax.plot(uv[:, 0], uv[:, 1], "x", ms=5, color="white", mew=1.0)
        # crop to the subject (silhouette box with a margin), inside the image
        sil = np.asarray(frame.silhouettes[name], bool)
        if sil.any():
            vv, uu = np.nonzero(sil)
            pad = 0.15 * max(np.ptp(uu), np.ptp(vv)) + 10
            u0, u1 = max(-0.5, uu.min() - pad), min(cam.width - 0.5, uu.max() + pad)
            v0, v1 = max(-0.5, vv.min() - pad), min(cam.height - 0.5, vv.max() + pad)
        else:
            u0, u1, v0, v1 = -0.5, cam.width - 0.5, -0.5, cam.height - 0.5
        ax.set_xlim(u0, u1)
        ax.set_ylim(v1, v0)
        ax.set_title(f"camera {name}  (o estimated joints, x truth)" if truth_joints_world
                     else f"camera {name}", fontsize=9)
        ax.set_axis_off()
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path)
    plt.close(fig)
    return path


def default_overlay_cameras(rig, n: int, forward_world: np.ndarray | None = None,
                            centre_world: np.ndarray | None = None) -> list[str]:
    """``n`` cameras to draw the skeleton on.

    With the subject's ``forward_world`` and position ``centre_world``: the
    camera most in front of the subject, then the one most to its side
    (then the ones nearest to evenly spaced bearings). Otherwise ``n``
    cameras spread evenly over the rig's order.
    """
    names = list(rig.names)
    n = max(1, min(n, len(names)))
    if forward_world is None or centre_world is None:
        return [names[(i * len(names)) // n] for i in range(n)]
    fwd = np.asarray(forward_world, float)
    side = np.cross([0.0, 0.0, 1.0], fwd)
    bearings = []
    for cam in rig:
        d = np.asarray(cam.center_world, float) - np.asarray(centre_world, float)
        bearings.append(np.arctan2(d @ side, d @ fwd))  # 0 = straight in front
    bearings = np.asarray(bearings)
    wanted = [0.0, np.pi / 2] + [2 * np.pi * k / n for k in range(2, n)]
    out: list[str] = []
    for w in wanted[:n]:
        diff = np.abs(np.angle(np.exp(1j * (bearings - w))))
        if w == np.pi / 2:  # either side will do
            diff = np.minimum(diff, np.abs(np.angle(np.exp(1j * (bearings + w)))))
        for i in np.argsort(diff):
            if names[i] not in out:
                out.append(names[i])
                break
    return out


# ------------------------------------------------------------------ tables
def write_csv(path: str | Path, rows: Sequence[Mapping]) -> Path:
    """Write dict rows as CSV; the columns are the union of keys in first-seen order."""
    cols: list[str] = []
    for r in rows:
        for k in r:
            if k not in cols:
                cols.append(k)
    path = Path(path)
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        for r in rows:
            w.writerow({k: _fmt_csv(r.get(k, "")) for k in cols})
    return path


def _fmt_csv(v):
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.6g}"
    return v


def markdown_table(header: Sequence[str], rows: Sequence[Sequence]) -> str:
    """A GitHub-flavoured markdown table."""
    def cell(v):
        if isinstance(v, float):
            return "–" if math.isnan(v) else f"{v:.3g}" if abs(v) < 1000 else f"{v:.0f}"
        return str(v)

    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(cell(v) for v in r) + " |" for r in rows]
    return "\n".join(out)


def plot_suite(rows: Sequence[Mapping], methods: Sequence[str], classes: Sequence[str], out_dir: Path) -> list[Path]:
    """Suite plots: label accuracy by pose class and method; joint-error CDF per method.

    ``rows`` are the per-case rows of the eval CSV (keys ``method``,
    ``pose_class``, ``label_acc_strict``, ``label_acc_mirror``, and per-joint
    errors in ``joint_errors_mm``, a list).
    """
    plt = _plt()
    paths = []
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), dpi=90, sharey=True)
    width = 0.8 / max(1, len(methods))
    for ax, key, name in zip(axes, ("label_acc_strict", "label_acc_mirror"),
                             ("strict", "mirror-invariant"), strict=True):
        for mi, m in enumerate(methods):
            vals = []
            for c in classes:
                v = [r.get(key, np.nan) for r in rows if r["method"] == m and r["pose_class"] == c]
                vals.append(100 * float(np.nanmean(v)) if v else np.nan)
            x = np.arange(len(classes)) + (mi - (len(methods) - 1) / 2) * width
            ax.bar(x, vals, width, label=m)
        ax.set_xticks(np.arange(len(classes)), classes)
        ax.set_title(f"voxel label accuracy, {name}", fontsize=10)
        ax.set_ylim(0, 100)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("%")
    axes[1].legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    p = out_dir / "label_accuracy.png"
    fig.savefig(p)
    plt.close(fig)
    paths.append(p)

    fig, ax = plt.subplots(figsize=(6, 4), dpi=90)
    for m in methods:
        sel = [r for r in rows if r["method"] == m]
        errs = np.sort(np.concatenate(
            [np.asarray(r.get("joint_errors_mm", []), float) for r in sel] or [np.zeros(0)]
        ))
        # missing joints count in the denominator: they are never within any error
        total = errs.size + sum(int(r.get("joints_missing", 0) or 0) for r in sel)
        if errs.size:
            ax.plot(np.r_[0.0, errs], np.r_[0.0, np.arange(1, errs.size + 1) / total], label=m)
    ax.axvline(20, color="k", ls=":", lw=0.8)
    ax.text(21, 0.02, "2 cm", fontsize=7)
    ax.set_xlabel("joint error, mirror-invariant (mm)")
    ax.set_ylabel("fraction of truth joints (missing ones never count)")
    ax.set_ylim(0, 1)
    ax.set_xlim(0, 300)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    p = out_dir / "joint_error_cdf.png"
    fig.savefig(p)
    plt.close(fig)
    paths.append(p)
    return paths
