"""The end-to-end pipeline: carve -> segment -> register, per frame and per capture.

:func:`run_frame` runs one frame in memory and returns a :class:`FrameResult`;
:func:`write_frame_outputs` writes its files; :func:`run_capture` does both for
every frame of a capture into a results folder (atomically), over a process
pool, and writes the sequence files (TRC, summary).

The results folder::

    OUT/
      summary.json                 config, per-frame status, timings per stage, totals
      config.toml                  the effective configuration (re-runnable with --config)
      joints.trc                   joints of every registered frame (TRC, millimetres)
      frames/<frame>/
        summary.json               status, messages of each stage, timings, figures (scores with truth)
        labels.npz                 grid (origin_m, voxel_size_m, occupancy) + labels (uint8 volume)
        joints.json                joint positions (metres)
        skeleton.json              skeleton curve per part (metres)
        mesh.ply                   surface of the carved volume
        registration.txt           the registration report (every candidate, with its probability)
        labels.png                 labelled voxels from three sides
        skeleton_cameras.png       skeleton projected onto camera views
        eigenspace.png             the Laplacian eigenmap coloured by segment
        segments.png               the segments and their curves in 3-D
"""

from __future__ import annotations

import json
import os
import time
import traceback
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from capture import (
    Capture,
    EigenbodyError,
    Frame,
    Rig,
    atomic_output_dir,
    read_capture,
)

from .config import Config, config_to_dict, default_config, dump_config

__all__ = [
    "FrameResult",
    "run_frame",
    "write_frame_outputs",
    "frame_summary",
    "run_capture",
    "load_model",
    "labels_of_grid",
    "prune_spurs",
]


@dataclass(frozen=True, eq=False)
class FrameResult:
    """The result of one frame.

    Attributes
    ----------
    frame_id : str
    ok : bool
        True when every stage found its structure (a registration exists).
    stage : str
        ``"done"``, or the stage that found no structure (``"carve"``,
        ``"segment"``, ``"register"``).
    message : str
        Why it stopped, or the registration's summary.
    carve : carve.CarveResult
    segmentation : segment.Segmentation or None
    registration : register.Registration or None
    points_world : (n, 3) float64
        Centres of the carved voxels (metres), in ``grid.occupied_indices()`` order.
    labels : (n,) uint8
        Part id of each carved voxel (0 = unassigned), same order.
    timings_s : dict stage -> seconds
    pruned : (nx, ny, nz) bool or None
        Carved voxels removed as spurs before segmentation
        (``PipelineParams.min_voxel_neighbours``); they take the label of the
        nearest labelled voxel.
    """

    frame_id: str
    ok: bool
    stage: str
    message: str
    carve: object
    segmentation: object | None
    registration: object | None
    points_world: np.ndarray
    labels: np.ndarray
    timings_s: dict = field(default_factory=dict)
    pruned: np.ndarray | None = None

    @property
    def grid(self):
        """The carved grid (every score and output is on its voxels)."""
        return self.carve.grid if self.carve is not None else None


def load_model(name_or_path: str):
    """The body model for ``register``: a file path, or the name of one register ships."""
    import register

    p = Path(name_or_path)
    if p.suffix.lower() in (".json", ".toml") or p.exists():
        return register.load_body_model(p)
    try:
        return register.load_body_model(register.builtin_model_path(name_or_path))
    except EigenbodyError as exc:
        raise EigenbodyError(
            f"--pipeline.model: {name_or_path!r} is neither a body-model file nor a model register ships "
            f"({exc})"
        ) from exc


def labels_of_grid(grid, segmentation, registration, pruned: np.ndarray | None = None
                   ) -> tuple[np.ndarray, np.ndarray]:
    """The label volume (nx, ny, nz) uint8 and the (n,) labels of the occupied voxels.

    ``pruned`` voxels (spurs removed before segmentation) take the label of
    the nearest labelled voxel, so that every carved voxel is labelled as a
    user expects; other voxels the segmentation did not process stay 0.
    """
    from scipy import ndimage

    import register

    volume = np.asarray(register.label_volume(grid, segmentation, registration), np.uint8)
    if pruned is not None and pruned.any() and volume.any():
        _, nearest = ndimage.distance_transform_edt(volume == 0, return_indices=True)
        src = tuple(n[pruned] for n in nearest)
        volume[pruned] = volume[src]
    idx = grid.occupied_indices()
    return volume, volume[idx[:, 0], idx[:, 1], idx[:, 2]]


def prune_spurs(occupancy: np.ndarray, min_neighbours: int, max_rounds: int = 10) -> np.ndarray:
    """Remove one-voxel spurs: voxels with fewer than ``min_neighbours`` of 26 neighbours.

    Repeated until nothing changes (at most ``max_rounds``), then the largest
    26-connected component is kept. Visual hulls grow thin "whiskers" (single
    columns of voxels where the silhouette cones leave a sliver); each is a
    free-ended 1-D chain that gets a Laplacian eigenvector of its own with a
    huge amplitude at its tip, which hides the body's real chains from the
    spline growing (docs/evaluation.md, "Departures").

    Parameters
    ----------
    occupancy : (nx, ny, nz) bool
    min_neighbours : int
        0 disables.

    Returns
    -------
    (nx, ny, nz) bool
        The pruned occupancy (a subset of the input).
    """
    from scipy import ndimage

    occ = np.asarray(occupancy, bool).copy()
    if min_neighbours <= 0 or not occ.any():
        return occ
    k = np.ones((3, 3, 3), np.int16)
    k[1, 1, 1] = 0
    for _ in range(max_rounds):
        n = ndimage.convolve(occ.astype(np.int16), k, mode="constant")
        drop = occ & (n < min_neighbours)
        if not drop.any():
            break
        occ[drop] = False
    lab, nc = ndimage.label(occ, np.ones((3, 3, 3)))
    if nc > 1:
        sizes = np.bincount(lab.ravel())
        sizes[0] = 0
        occ = lab == int(np.argmax(sizes))
    return occ


def run_frame(rig: Rig, frame: Frame, config: Config | None = None, model=None) -> FrameResult:
    """Carve, segment and register one frame.

    Parameters
    ----------
    rig : capture.Rig
    frame : capture.Frame
    config : Config, optional
        Defaults: every stage's dataclass defaults.
    model : register body model, optional
        Default: ``load_model(config.pipeline.model)``.

    Returns
    -------
    FrameResult
        ``ok=False`` with ``stage`` and ``message`` when a stage found no
        structure; the stages after it are not run.
    """
    import carve
    import register
    import segment

    config = default_config() if config is None else config
    if model is None:
        model = load_model(config["pipeline"].model)
    if config["carve"].best_of_phases > 1:  # several carve grids; the most probable registration wins
        from ._grid_phases import run_frame_phases
        return run_frame_phases(rig, frame, config, model)
    timings: dict[str, float] = {}
    sil = dict(frame.silhouettes)
    if config["pipeline"].clean_silhouettes:
        import capture

        t0 = time.perf_counter()
        sp = config["silhouette"] if "silhouette" in config else capture.SilhouetteParams()
        sil = {name: capture.clean_mask(m, sp) for name, m in sil.items()}
        timings["silhouettes"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    cres = carve.carve_frame(rig, sil, config["carve"], config["pipeline"].carve_bounds())
    timings["carve"] = time.perf_counter() - t0
    grid = cres.grid
    pts = grid.occupied_centers() if grid is not None else np.zeros((0, 3))
    empty = np.zeros(len(pts), np.uint8)
    if not cres.ok or grid is None or grid.count == 0:
        return FrameResult(frame.frame_id, False, "carve", f"carve: {cres.message}", cres, None,
                           None, pts, empty, timings)

    t0 = time.perf_counter()
    pruned = None
    seg_grid = grid
    min_nb = config["pipeline"].min_voxel_neighbours
    if min_nb > 0:
        kept = prune_spurs(grid.occupancy, min_nb)
        pruned = grid.occupancy & ~kept
        if pruned.any() and kept.any():
            seg_grid = carve.VoxelGrid(grid.origin_m, grid.voxel_size_m, kept)
        timings["prune"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    seg = segment.segment_grid(seg_grid, config["segment"])
    timings["segment"] = time.perf_counter() - t0
    if not seg.ok:
        return FrameResult(frame.frame_id, False, "segment", f"segment: {seg.message}", cres, seg,
                           None, pts, empty, timings, pruned)

    t0 = time.perf_counter()
    reg = register.register(seg, model, config["register"])
    timings["register"] = time.perf_counter() - t0
    if not reg.ok:
        return FrameResult(frame.frame_id, False, "register", f"register: {reg.message}", cres,
                           seg, reg, pts, empty, timings, pruned)
    _, labels = labels_of_grid(grid, seg, reg, pruned)
    return FrameResult(frame.frame_id, True, "done", reg.message, cres, seg, reg, pts, labels,
                       timings, pruned)


# ------------------------------------------------------------------ outputs
def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, Path):
        return str(o)
    if isinstance(o, float) and not np.isfinite(o):
        return None
    if hasattr(o, "__dataclass_fields__"):
        return {k: getattr(o, k) for k in o.__dataclass_fields__}
    return str(o)


def _clean(o):
    """JSON-safe copy: NaN/inf -> None, numpy -> lists."""
    if isinstance(o, dict):
        return {str(k): _clean(v) for k, v in o.items()}
    if isinstance(o, list | tuple):
        return [_clean(v) for v in o]
    if isinstance(o, np.ndarray):
        return _clean(o.tolist())
    if isinstance(o, np.generic):
        return _clean(o.item())
    if isinstance(o, float) and not np.isfinite(o):
        return None
    return o


def write_json(path: Path, data) -> None:
    path.write_text(json.dumps(_clean(data), indent=1, default=_json_default) + "\n")


def frame_summary(result: FrameResult, score=None) -> dict:
    """A JSON-ready summary of one frame (status, figures of each stage, timings, scores)."""
    c = result.carve
    out: dict = {
        "frame": result.frame_id,
        "ok": result.ok,
        "stage": result.stage,
        "message": result.message,
        "timings_s": dict(result.timings_s),
        "pruned_voxels": int(result.pruned.sum()) if result.pruned is not None else 0,
    }
    if c is not None:
        fig = c.figures()
        out["carve"] = {k: fig[k] for k in ("ok", "message", "n_voxels", "volume_m3", "voxel_size_m",
                                            "shape", "reprojection_iou_mean", "reprojection_iou_min",
                                            "reprojection_iou", "cleanup") if k in fig}
    s = result.segmentation
    if s is not None:
        out["segment"] = {
            "ok": bool(s.ok),
            "message": s.message,
            "n_nodes": s.n_nodes,
            "n_segments": len(s.segments),
            "segment_types": [int(x.seg_type) for x in s.segments],
            "unassigned_fraction": float(np.mean(s.segment_id < 0)) if s.n_nodes else None,
            "dropped_components": list(s.dropped_components),
        }
    r = result.registration
    if r is not None:
        out["register"] = {
            "ok": bool(r.ok),
            "message": r.message,
            "probability": float(r.best.probability) if r.best is not None else None,
            "assignment": _clean(r.best.assignment) if r.best is not None else None,
            "n_candidates": len(r.candidates),
            "missing_parts": list(r.missing_parts),
            "left_right_confident": bool(r.left_right_confident),
            "stature_m": float(r.stature_m),
        }
        out["joints_world"] = {k: np.asarray(v, float).tolist() for k, v in r.joints_world.items()}
    if score is not None:
        out["score"] = score.to_dict()
    return out


def write_frame_outputs(result: FrameResult, rig: Rig, frame: Frame, out_dir: Path,
                        config: Config, score=None) -> dict:
    """Write one frame's files into ``out_dir`` (created) and return its summary.

    What is written depends on how far the frame got: a frame that stopped at
    ``segment`` still gets its grid, mesh and pictures of the voxels.
    """
    import register
    import segment

    from . import report

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    p = config["pipeline"]
    t0 = time.perf_counter()
    grid = result.grid
    seg, reg = result.segmentation, result.registration
    title = f"frame {result.frame_id}: {result.stage if not result.ok else 'registered'}"
    if grid is not None:
        if result.ok:
            volume, _ = labels_of_grid(grid, seg, reg, result.pruned)
        else:
            volume = np.zeros(grid.shape, np.uint8)
        np.savez_compressed(
            out_dir / "labels.npz",
            origin_m=grid.origin_m,
            voxel_size_m=np.float64(grid.voxel_size_m),
            occupancy=grid.occupancy,
            labels=volume,
        )
        if p.mesh and grid.count > 0:
            grid.write_mesh(out_dir / "mesh.ply")
    if reg is not None and result.ok:
        register.write_joints_json(out_dir / "joints.json", reg)
        write_json(out_dir / "skeleton.json", {
            "units": "m", "frame": "world",
            "parts": {k: np.asarray(v, float).tolist() for k, v in reg.skeleton_world.items()},
        })
    if reg is not None:
        (out_dir / "registration.txt").write_text(register.format_report(reg) + "\n")
    if p.pictures and grid is not None and grid.count > 0:
        skel = reg.skeleton_world if (reg is not None and result.ok) else None
        fwd = report.forward_from_joints(reg.joints_world) if skel is not None else None
        report.plot_labelled_voxels(result.points_world, result.labels, out_dir / "labels.png",
                                    title=title, voxel_size_m=grid.voxel_size_m,
                                    skeleton_world=skel, forward_world=fwd)
        if skel is not None:
            truth_j = None
            if frame.truth:
                try:
                    import synth

                    truth_j = synth.body_from_truth(frame.truth).joints_world
                except (ImportError, EigenbodyError, KeyError):
                    truth_j = None
            report.plot_skeleton_overlay(
                rig, frame, skel, reg.joints_world, out_dir / "skeleton_cameras.png",
                cameras=report.default_overlay_cameras(
                    rig, p.overlay_cameras, fwd,
                    reg.joints_world.get("pelvis", np.mean(result.points_world, axis=0))),
                truth_joints_world=truth_j, title=title,
            )
        if seg is not None and seg.n_nodes > 0:
            # subsampled: a scatter matrix of every voxel takes seconds to draw
            segment.plot_eigenspace(seg, out_dir / "eigenspace.png", max_points=4000,
                                    dims=range(min(4, seg.embedding.shape[1])))
            segment.plot_segments_3d(seg, out_dir / "segments.png", max_points=8000)
    summary = frame_summary(result, score)
    summary["timings_s"]["outputs"] = time.perf_counter() - t0
    write_json(out_dir / "summary.json", summary)
    return summary


# ------------------------------------------------------------------ sequences
_WORKER: dict = {}


def _worker_init(root: str | None, config: Config) -> None:
    # limit BLAS threads per worker: the pool is the parallelism
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    _WORKER["capture"] = read_capture(root) if root is not None else None
    _WORKER["config"] = config
    _WORKER["model"] = load_model(config["pipeline"].model)


def _process(frame_or_id, rig: Rig, frames_dir: str, score_truth: bool) -> dict:
    cap = _WORKER.get("capture")
    config = _WORKER["config"]
    frame = cap.frame(frame_or_id) if isinstance(frame_or_id, str) else frame_or_id
    try:
        result = run_frame(rig, frame, config, _WORKER["model"])
        sc = None
        if score_truth and frame.truth:
            from .scoring import score_frame

            sc = score_frame(result.points_world, result.labels, result.registration if result.ok
                             else None, frame.truth)
        return write_frame_outputs(result, rig, frame, Path(frames_dir) / frame.frame_id, config, sc)
    except EigenbodyError:
        raise
    except Exception as exc:  # a bug in a stage: record it, keep the run going
        return {
            "frame": frame.frame_id, "ok": False, "stage": "error",
            "message": f"{type(exc).__name__}: {exc}",
            "traceback": traceback.format_exc(), "timings_s": {},
        }


def _plain(o):
    if isinstance(o, Mapping):
        return {k: _plain(v) for k, v in o.items()}
    if isinstance(o, list | tuple):
        return type(o)(_plain(v) for v in o)
    return o


def _picklable(frame: Frame) -> Frame:
    """The frame with plain dicts (mapping proxies do not pickle) for a worker process."""
    return Frame(frame.frame_id, dict(frame.silhouettes), dict(frame.images or {}),
                 _plain(frame.truth) if frame.truth is not None else None)


def run_capture(
    capture: Capture,
    out_dir: str | os.PathLike,
    config: Config | None = None,
    workers: int = 1,
    frames: Sequence[str] | None = None,
    progress: bool = True,
    overwrite: bool = False,
    score: bool = True,
) -> dict:
    """Run every frame (or ``frames``) of ``capture`` into the results folder ``out_dir``.

    Parameters
    ----------
    capture : capture.Capture
        Read from a folder (frames load lazily, in the workers) or built in memory.
    out_dir : path
        Results folder, written atomically (see module docstring for its layout).
    config : Config, optional
    workers : int
        Processes; 1 runs in this process.
    frames : sequence of str, optional
        Frame ids to run (default all).
    progress : bool
        Show a tqdm progress bar.
    overwrite : bool
        Replace an existing results folder.
    score : bool
        Score frames that carry ground truth (synth captures).

    Returns
    -------
    dict
        The run summary (also written as ``summary.json``).
    """
    from tqdm import tqdm

    config = default_config() if config is None else config
    ids = list(capture.frame_ids if frames is None else frames)
    unknown = [f for f in ids if f not in capture.frame_ids]
    if unknown:
        raise EigenbodyError(
            f"--frames: no frame(s) {', '.join(unknown[:5])} in the capture; it has "
            f"{', '.join(capture.frame_ids[:10])}{' ...' if len(capture) > 10 else ''}"
        )
    if workers < 1:
        raise EigenbodyError(f"--workers: expected a positive number, got {workers}")
    root = str(capture.root) if capture.root is not None else None
    t_start = time.perf_counter()
    summaries: dict[str, dict] = {}
    with atomic_output_dir(out_dir, overwrite=overwrite) as tmp:
        frames_dir = tmp / "frames"
        frames_dir.mkdir()
        bar = tqdm(total=len(ids), desc="frames", unit="frame", disable=not progress or len(ids) < 2)
        jobs = ids if root is not None else [_picklable(capture.frame(f)) for f in ids]
        if workers == 1 or len(ids) == 1:
            _worker_init(root, config)
            if root is None:
                _WORKER["capture"] = None
            for job in jobs:
                s = _process(job, capture.rig, str(frames_dir), score)
                summaries[s["frame"]] = s
                bar.update(1)
        else:
            import multiprocessing as mp

            ctx = mp.get_context("spawn")
            with ProcessPoolExecutor(min(workers, len(ids)), mp_context=ctx,
                                     initializer=_worker_init, initargs=(root, config)) as pool:
                futs = [pool.submit(_process, job, capture.rig, str(frames_dir), score) for job in jobs]
                for fut in as_completed(futs):
                    s = fut.result()
                    summaries[s["frame"]] = s
                    bar.update(1)
        bar.close()
        ordered = [summaries[f] for f in ids]
        has_trc = _write_trc(tmp / "joints.trc", ordered, capture)
        (tmp / "config.toml").write_text(dump_config(config))
        run = _run_summary(ordered, config, capture, time.perf_counter() - t_start, workers)
        run["trc"] = "joints.trc" if has_trc else None
        write_json(tmp / "summary.json", run)
    return run


def _write_trc(path: Path, summaries: list[dict], capture: Capture) -> bool:
    """One TRC for the sequence (frames without a registration have empty cells)."""
    import register

    joints = [{k: np.asarray(v, float) for k, v in s.get("joints_world", {}).items()}
              for s in summaries]
    if not any(joints):
        return False
    rate = capture.metadata.get("frame_rate_hz", capture.metadata.get("fps", 30.0))
    register.write_trc(path, joints, rate_hz=float(rate or 30.0))
    return True


def _run_summary(summaries: list[dict], config: Config, capture: Capture, wall_s: float,
                 workers: int) -> dict:
    stages = ("carve", "segment", "register", "outputs")
    per_stage = {st: [s["timings_s"].get(st) for s in summaries if st in s["timings_s"]]
                 for st in stages}
    out = {
        "capture": str(capture.root) if capture.root is not None else "(in memory)",
        "n_frames": len(summaries),
        "n_registered": sum(bool(s["ok"]) for s in summaries),
        "stopped_at": {st: [s["frame"] for s in summaries if s["stage"] == st]
                       for st in ("carve", "segment", "register", "error")},
        "wall_s": wall_s,
        "workers": workers,
        "timings_s": {st: {"total": float(np.sum(v)), "mean": float(np.mean(v))}
                      for st, v in per_stage.items() if v},
        "config": config_to_dict(config),
        "frames": summaries,
    }
    scored = [s["score"] for s in summaries if "score" in s]
    if scored:
        out["score"] = {
            "n_frames": len(scored),
            "label_accuracy_strict": float(np.mean([s["strict"]["label_accuracy"] for s in scored])),
            "label_accuracy_mirror_invariant": float(
                np.mean([s["mirror_invariant"]["label_accuracy"] for s in scored])),
            "registration_correct_strict": float(
                np.mean([s["strict"]["registration_correct"] for s in scored])),
            "registration_correct_mirror_invariant": float(
                np.mean([s["mirror_invariant"]["registration_correct"] for s in scored])),
        }
    return out
