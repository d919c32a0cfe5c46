"""Picture of a registration: nodes coloured by part, skeleton curves and joints (PNG)."""

from __future__ import annotations

import os

import numpy as np

from segment import Segmentation

from ._model import BodyModel, default_body_model
from ._records import Registration

__all__ = ["plot_registration"]

_COLOURS = ["#bbbbbb", "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b",
            "#e377c2", "#17becf", "#bcbd22"]


def plot_registration(path: str | os.PathLike, segmentation: Segmentation,
                      registration: Registration, truth_joints: dict | None = None,
                      title: str = "", max_points: int = 20000,
                      model: BodyModel | None = None) -> None:
    """Write a PNG: two views (front and side) of the labelled nodes with skeleton and joints.

    Parameters
    ----------
    path : path
        Destination ``.png``.
    truth_joints : dict name -> (3,), optional
        Drawn as black crosses beside the estimates (red dots).
    max_points : int
        Nodes drawn at most (a seeded subsample above it).
    model : BodyModel, optional
        For the legend's part names (default: the human model).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pts = np.asarray(segmentation.points_world, np.float64)
    if pts.shape[1] == 2:
        pts = np.column_stack([pts, np.zeros(len(pts))])
    lab = np.asarray(registration.labels)
    sel = np.arange(len(pts))
    if len(sel) > max_points:
        sel = np.sort(np.random.default_rng(0).choice(len(pts), max_points, replace=False))
    fig = plt.figure(figsize=(12, 6.5))
    for k, (elev, azim, name) in enumerate(((10, -90, "seen from -y"), (10, 0, "seen from +x"))):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        cols = [_COLOURS[int(v) % len(_COLOURS)] for v in lab[sel]]
        ax.scatter(pts[sel, 0], pts[sel, 1], pts[sel, 2], c=cols, s=2, alpha=0.25, depthshade=False)
        for _part, c in registration.skeleton_world.items():
            c = np.asarray(c)
            ax.plot(c[:, 0], c[:, 1], c[:, 2], "k-", lw=1.5)
            ax.scatter(*c[0], c="k", s=12, marker="o")
        for jn, p in registration.joints_world.items():
            ax.scatter(*p, c="red", s=25, depthshade=False)
            if k == 0:
                ax.text(*p, " " + jn, fontsize=6)
        if truth_joints:
            for p in truth_joints.values():
                ax.scatter(*np.asarray(p), c="black", s=30, marker="x", depthshade=False)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        mid, r = (lo + hi) / 2, (hi - lo).max() / 2
        ax.set_xlim(mid[0] - r, mid[0] + r)
        ax.set_ylim(mid[1] - r, mid[1] + r)
        ax.set_zlim(mid[2] - r, mid[2] + r)
        ax.view_init(elev=elev, azim=azim)
        ax.set_xlabel("x")
        ax.set_ylabel("y")
        ax.set_zlabel("z")
        ax.set_title(name)
    model = default_body_model() if model is None else model
    name_of = {p.label_id: p.name for p in model.parts}
    handles = [plt.Line2D([], [], ls="", marker="o", color=_COLOURS[0], label="unassigned")]
    for i in sorted(set(int(v) for v in np.unique(lab)) - {0}):
        handles.append(plt.Line2D([], [], ls="", marker="o", color=_COLOURS[i % len(_COLOURS)],
                                  label=name_of.get(i, f"id {i}")))
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=8)
    conf = "confident" if registration.left_right_confident else "NOT confident"
    fig.suptitle(f"{title}  L/R {conf}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
