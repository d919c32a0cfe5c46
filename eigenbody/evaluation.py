"""Evaluation suites: synthetic poses x subjects x rigs, scored for the method and baselines.

A suite is a JSON file (``eigenbody/suites/<name>.json``, or any path) with
``blocks``; each block is the product of its ``poses`` and ``subjects``
(synth subject seeds) with one ``rig`` and one ``noise`` model (``null`` =
clean silhouettes). ``config`` holds stage-parameter overrides (same sections
and keys as a config file); ``baselines`` names the baselines run beside the
method on the same voxels and eigenmap.

Every case is one frame: synthesised, carved, segmented, registered by the
method and by each baseline, and scored (:mod:`eigenbody.scoring`), strict and
mirror-invariant.
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
import traceback
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from capture import JOINTS, PARTS, EigenbodyError, atomic_output_dir

from .config import Config, apply_overrides, config_to_dict, default_config, dump_config

__all__ = [
    "Case",
    "Suite",
    "SUITES",
    "load_suite",
    "run_case",
    "run_suite",
    "phase_configs",
    "class_table",
    "METHOD",
]

#: Name of the paper's method in tables.
METHOD = "eigenbody"
SUITES = ("quick", "standard", "heldout")
POSE_CLASSES = ("open", "contact", "other")


@dataclass(frozen=True)
class Case:
    """One frame of a suite.

    Attributes
    ----------
    case_id : str
        ``<block>-<pose>-s<subject>``.
    block, pose, pose_class : str
    subject : int
        Subject seed given to ``synth.synthesize`` (``random_subject(seed, "any")``).
    rig : dict
        Keyword arguments of ``synth.ring_rig``.
    noise : dict or None
        Noise model given to ``synth.synthesize``.
    seed : int
        Seed of the case (heading, noise).
    """

    case_id: str
    block: str
    pose: str
    pose_class: str
    subject: int
    rig: dict
    noise: dict | None
    seed: int


@dataclass(frozen=True)
class Suite:
    name: str
    description: str
    source: str
    cases: tuple[Case, ...]
    config: dict = field(default_factory=dict)
    baselines: tuple[str, ...] = ()


def _suite_path(name_or_path: str) -> Path:
    p = Path(name_or_path)
    if p.suffix == ".json" or p.exists():
        return p
    if name_or_path not in SUITES:
        raise EigenbodyError(
            f"--suite: expected {' or '.join(SUITES)} or a suite .json file, got {name_or_path!r}"
        )
    return Path(str(resources.files("eigenbody") / "suites" / f"{name_or_path}.json"))


def load_suite(name_or_path: str) -> Suite:
    """Read a suite (by name: ``quick``, ``standard``, ``heldout``; or a JSON path) and expand its cases."""
    import synth

    from .baselines import BASELINES

    path = _suite_path(name_or_path)
    from capture import read_json

    d = read_json(path, "suite file")
    if not isinstance(d, dict) or not isinstance(d.get("blocks"), list) or not d["blocks"]:
        raise EigenbodyError(f"{path}: a suite needs a non-empty list 'blocks'")
    known = {"name", "description", "seed", "config", "baselines", "blocks"}
    extra = set(d) - known
    if extra:
        raise EigenbodyError(f"{path}: unknown suite key(s) {', '.join(sorted(extra))}")
    base_seed = int(d.get("seed", 0))
    baselines = tuple(d.get("baselines", BASELINES))
    bad = [b for b in baselines if b not in BASELINES]
    if bad:
        raise EigenbodyError(f"{path}: unknown baseline(s) {', '.join(bad)}; known: {', '.join(BASELINES)}")
    cases = []
    for bi, block in enumerate(d["blocks"]):
        bname = str(block.get("name", f"block{bi}"))
        for key in ("poses", "subjects", "rig"):
            if key not in block:
                raise EigenbodyError(f"{path}: block {bname!r} has no {key!r}")
        for pose in block["poses"]:
            if pose not in synth.POSES:
                raise EigenbodyError(
                    f"{path}: block {bname!r}: unknown pose {pose!r}; synth has {', '.join(synth.POSES)}"
                )
            for subject in block["subjects"]:
                seed = int(np.random.default_rng([base_seed, bi, list(synth.POSES).index(pose),
                                                  int(subject)]).integers(2**31))
                cases.append(Case(
                    case_id=f"{bname}-{pose}-s{subject}", block=bname, pose=pose,
                    pose_class=synth.POSE_CLASS.get(pose, "other"), subject=int(subject),
                    rig=dict(block["rig"]), noise=block.get("noise"), seed=seed,
                ))
    return Suite(
        name=str(d.get("name", path.stem)),
        description=str(d.get("description", "")),
        source=str(path),
        cases=tuple(cases),
        config=dict(d.get("config", {})),
        baselines=baselines,
    )


# ------------------------------------------------------------------ one case
def _synth_case(case: Case):
    import synth

    rig = synth.ring_rig(**case.rig)
    rng = np.random.default_rng(case.seed)
    heading_deg = float(rng.uniform(-180.0, 180.0))
    cap = synth.synthesize(pose=case.pose, subject=case.subject, rig=rig, frames=1,
                           noise=case.noise, seed=case.seed, heading_deg=heading_deg)
    return cap, heading_deg


def _score_row(case: Case, method: str, fs, ok: bool, message: str, timings: dict) -> dict:
    row = {
        "case": case.case_id, "block": case.block, "pose": case.pose,
        "pose_class": case.pose_class, "subject": case.subject, "method": method,
        "ok": ok, "message": message.replace("\n", " ")[:300],
    }
    for tag, sc in (("strict", fs.strict), ("mirror", fs.mirror_invariant)):
        row[f"label_acc_{tag}"] = sc.label_accuracy
        row[f"reg_correct_{tag}"] = bool(sc.registration_correct)
        row[f"mean_iou_{tag}"] = sc.mean_iou
        row[f"joint_median_mm_{tag}"] = sc.joint_median_mm
        row[f"joint_p90_mm_{tag}"] = sc.joint_p90_mm
        row[f"curve_mm_{tag}"] = sc.curve_distance_mean_mm
    row["mirrored"] = fs.mirrored
    row["n_voxels"] = fs.n_voxels
    row["joints_missing"] = len(fs.mirror_invariant.joints_missing)
    for p in PARTS:
        row[f"iou_{p}"] = fs.mirror_invariant.part_iou[p]
    for t, v in timings.items():
        row[f"time_{t}_s"] = v
    # lists kept for the joint CDF and the per-joint table (not in the CSV)
    row["joint_errors_mm"] = list(fs.mirror_invariant.joint_error_mm.values())
    row["joint_errors_strict_mm"] = list(fs.strict.joint_error_mm.values())
    row["joint_error_by_name"] = dict(fs.mirror_invariant.joint_error_mm)
    return row


def run_case(case: Case, config: Config, baselines: Sequence[str] = (), model=None,
             pictures_dir: Path | None = None) -> list[dict]:
    """Synthesise, reconstruct and score one case, for the method and each baseline.

    Returns one row (dict) per method; failures (a stage that found no
    structure, or an error) are rows with ``ok=False`` and scores of the
    labels as they are (all unassigned when nothing was registered).
    """
    import register

    from . import baselines as bl
    from .pipeline import labels_of_grid, load_model, run_frame, write_frame_outputs
    from .scoring import score_frame

    model = load_model(config["pipeline"].model) if model is None else model
    t0 = time.perf_counter()
    cap, heading = _synth_case(case)
    t_synth = time.perf_counter() - t0
    frame = cap.frame(0)
    res = run_frame(cap.rig, frame, config, model)
    timings = {"synth": t_synth, **res.timings_s}
    reg = res.registration if res.ok else None
    fs = score_frame(res.points_world, res.labels, reg, frame.truth)
    rows = [_score_row(case, METHOD, fs, res.ok, res.message, timings)]
    rows[0]["heading_deg"] = heading
    # what each stage found, for diagnosis (not scores)
    subj = dict(frame.truth.get("subject", {}) or {})
    rows[0]["stature_true_m"] = float(subj.get("stature_m", np.nan))
    rows[0]["subject_kind"] = str(subj.get("kind", ""))
    rows[0]["n_voxels_pruned"] = int(res.pruned.sum()) if res.pruned is not None else 0
    if res.segmentation is not None:
        rows[0]["n_segments"] = len(res.segmentation.segments)
        rows[0]["n_type2"] = sum(sg.seg_type == 2 for sg in res.segmentation.segments)
    if res.registration is not None:
        rows[0]["stature_est_m"] = float(res.registration.stature_m)
        rows[0]["left_right_confident"] = bool(res.registration.left_right_confident)
    if pictures_dir is not None:
        write_frame_outputs(res, cap.rig, frame, Path(pictures_dir) / case.case_id, config, fs)
    for name in baselines:
        t1 = time.perf_counter()
        # the baselines need the method's nodes (and, for k-means, its eigenmap), not its
        # chains: they still run when the spline growing found none
        sg = res.segmentation
        usable = sg is not None and sg.n_nodes > 0 and (
            name != "kmeans" or (sg.embedding.shape[0] == sg.n_nodes and np.any(sg.embedding)))
        if not usable:
            empty = np.zeros(len(res.points_world), np.uint8)
            bfs = score_frame(res.points_world, empty, None, frame.truth)
            rows.append(_score_row(case, name, bfs, False, f"{name}: no nodes or eigenmap ({res.message})", {}))
            continue
        try:
            bseg = bl.segment_baseline(name, res.segmentation, segment_params=config["segment"])
            t_seg = time.perf_counter() - t1
            breg = register.register(bseg, model, config["register"])
            if breg.ok:
                _, blabels = labels_of_grid(res.grid, bseg, breg, res.pruned)
            else:
                blabels = np.zeros(len(res.points_world), np.uint8)
            bfs = score_frame(res.points_world, blabels, breg if breg.ok else None, frame.truth)
            rows.append(_score_row(case, name, bfs, bool(breg.ok), breg.message,
                                   {"segment": t_seg, "register": time.perf_counter() - t1 - t_seg}))
        except EigenbodyError as exc:
            empty = np.zeros(len(res.points_world), np.uint8)
            bfs = score_frame(res.points_world, empty, None, frame.truth)
            rows.append(_score_row(case, name, bfs, False, f"{name}: {exc}", {}))
    return rows


# ------------------------------------------------------------------ suites
_W: dict = {}


def _init(configs: Sequence[Config]) -> None:
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
    from .pipeline import load_model

    _W["configs"] = list(configs)
    _W["model"] = load_model(configs[0]["pipeline"].model)


def _job(case: Case, baselines: Sequence[str], pictures_dir: str | None, phase: int = 0) -> list[dict]:
    config = _W["configs"][phase]
    extra = {"grid_phase": phase, "carve_margin_m": float(config["carve"].margin_m)}
    try:
        pics = None
        if pictures_dir:
            pics = Path(pictures_dir) / f"phase{phase}" if len(_W["configs"]) > 1 else Path(pictures_dir)
        rows = run_case(case, config, baselines, _W["model"], pics)
        return [{**r, **extra} for r in rows]
    except Exception as exc:  # recorded per case; the suite goes on
        return [{"case": case.case_id, "block": case.block, "pose": case.pose,
                 "pose_class": case.pose_class, "subject": case.subject, "method": m,
                 "ok": False, "message": f"error: {type(exc).__name__}: {exc}",
                 "traceback": traceback.format_exc(),
                 # a case that crashed scores as nothing found, so means do not hide it
                 "label_acc_strict": 0.0, "label_acc_mirror": 0.0,
                 "reg_correct_strict": False, "reg_correct_mirror": False,
                 "joints_missing": len(JOINTS), **extra}
                for m in (METHOD, *baselines)]


def phase_configs(config: Config, grid_phases: int) -> list[Config]:
    """``grid_phases`` copies of ``config`` whose carve grids lie at different sub-voxel phases.

    Phase ``j`` adds ``j / grid_phases`` of a voxel to ``carve.margin_m``, which moves the automatic bounds' low
    corner, and so every voxel centre, by that much along each axis (phase 0 is ``config`` itself). A suite's
    scores at one phase can be far from those at another (docs/evaluation.md, "The grid phase"): their mean over
    phases is the figure that does not reward tuning to one voxelisation.
    """
    if not isinstance(grid_phases, int) or grid_phases < 1:
        raise EigenbodyError(f"--grid-phases: expected a positive whole number, got {grid_phases!r}")
    carve = config["carve"]
    out = []
    for j in range(grid_phases):
        out.append(config.replace(carve=dataclasses.replace(
            carve, margin_m=carve.margin_m + j * carve.voxel_size_m / grid_phases)))
    return out


def suite_config(suite: Suite, config: Config | None = None) -> Config:
    """The suite's stage-parameter overrides applied on ``config`` (default: defaults)."""
    config = default_config() if config is None else config
    if suite.config:
        config = apply_overrides(config, suite.config, suite.source)
    return config


def _mean(rows, key) -> float:
    v = [float(r[key]) for r in rows if key in r and r[key] is not None]
    v = [x for x in v if np.isfinite(x)]
    return float(np.mean(v)) if v else float("nan")


def _median(rows, key) -> float:
    v = [float(r[key]) for r in rows if key in r and r[key] is not None]
    v = [x for x in v if np.isfinite(x)]
    return float(np.median(v)) if v else float("nan")


def class_table(rows: Sequence[Mapping], methods: Sequence[str]) -> list[dict]:
    """Aggregate per (method, pose class) plus ``all``.

    Rows: each pose class over the suite's first block, each further block
    (a noise variant) over all its poses, and ``all``. Label accuracy is the
    mean over cases; registration-correct the fraction
    of cases; joint median and p90 over every joint of every case of the class;
    curve distance the median over cases (one wild curve would swamp a mean).
    """
    out = []
    blocks = list(dict.fromkeys(r.get("block") for r in rows))
    first = blocks[0] if blocks else None
    classes = [c for c in POSE_CLASSES if any(r.get("pose_class") == c for r in rows)]
    classes += sorted({r.get("pose_class") for r in rows} - set(classes) - {None})
    # pose classes over the first (clean) block; each further block (a noise variant)
    # as one row over its poses; then everything
    groups = [(c, lambda r, c=c: r.get("block") == first and r["pose_class"] == c) for c in classes]
    groups += [(str(b), lambda r, b=b: r.get("block") == b) for b in blocks[1:]]
    groups += [("all", lambda r: True)]
    for m in methods:
        for c, keep in groups:
            sel = [r for r in rows if r["method"] == m and keep(r)]
            if not sel:
                continue
            jm = np.concatenate([np.asarray(r.get("joint_errors_mm", []), float) for r in sel])
            js = np.concatenate([np.asarray(r.get("joint_errors_strict_mm", []), float) for r in sel])
            out.append({
                "method": m, "pose_class": c, "n": len(sel),
                "failed": sum(not r.get("ok", False) for r in sel),
                "label_acc_strict": _mean(sel, "label_acc_strict"),
                "label_acc_mirror": _mean(sel, "label_acc_mirror"),
                "reg_correct_strict": _mean(sel, "reg_correct_strict"),
                "reg_correct_mirror": _mean(sel, "reg_correct_mirror"),
                "joint_median_mm_strict": float(np.median(js)) if js.size else float("nan"),
                "joint_median_mm_mirror": float(np.median(jm)) if jm.size else float("nan"),
                "joint_p90_mm_mirror": float(np.percentile(jm, 90)) if jm.size else float("nan"),
                "joints_missing": float(
                    sum(int(r.get("joints_missing", 0) or 0) for r in sel)
                    / max(1, sum(int(r.get("joints_missing", 0) or 0) + len(r.get("joint_errors_mm", []))
                                 for r in sel))),
                "curve_mm_mirror": _median(sel, "curve_mm_mirror"),
                "mean_iou_mirror": _mean(sel, "mean_iou_mirror"),
            })
    return out


def format_class_table(table: Sequence[Mapping]) -> str:
    """The by-class table as aligned text (what ``eigenbody eval`` prints)."""
    head = (f"{'method':<10} {'class':<8} {'n':>3} {'fail':>4} | {'acc strict':>10} {'acc mirror':>10} | "
            f"{'reg strict':>10} {'reg mirror':>10} | {'joint med':>9} {'p90':>6} {'miss':>4} {'curve':>6}")
    lines = [head, "-" * len(head)]
    for t in table:
        lines.append(
            f"{t['method']:<10} {t['pose_class']:<8} {t['n']:>3} {t['failed']:>4} | "
            f"{100 * t['label_acc_strict']:>9.1f}% {100 * t['label_acc_mirror']:>9.1f}% | "
            f"{100 * t['reg_correct_strict']:>9.0f}% {100 * t['reg_correct_mirror']:>9.0f}% | "
            f"{t['joint_median_mm_mirror']:>7.1f}mm {t['joint_p90_mm_mirror']:>6.0f} "
            f"{100 * t['joints_missing']:>3.0f}% {t['curve_mm_mirror']:>6.1f}"
        )
    return "\n".join(lines)


def _markdown(suite: Suite, table, rows, methods, wall_s, workers, plots, phase_tables=()) -> str:
    from .report import markdown_table

    phases = f" at {len(phase_tables)} grid phases" if phase_tables else ""
    md = [f"# Evaluation: suite `{suite.name}`", "", suite.description, "",
          f"{len(suite.cases)} cases{phases}, methods {', '.join(methods)}; wall time {wall_s:.0f} s "
          f"with {workers} worker(s).", "",
          "Label accuracy: fraction of carved voxels (phantoms included) with the truth part. "
          "Registration correct: every part's voxels have that part as majority truth. "
          "Joint errors over all joints of all cases of the class. Mirror-invariant scores take "
          "the better of the labelling and its left/right mirror (definitions: docs/evaluation.md).",
          "", "## By pose class", ""]
    md.append(markdown_table(
        ["method", "class", "n", "failed", "label acc strict", "label acc mirror-inv",
         "reg. correct strict", "reg. correct mirror-inv", "joint median mm (strict)",
         "joint median mm (mirror-inv)", "joint p90 mm", "joints missing", "curve mm"],
        [[t["method"], t["pose_class"], t["n"], t["failed"],
          f"{100 * t['label_acc_strict']:.1f} %", f"{100 * t['label_acc_mirror']:.1f} %",
          f"{100 * t['reg_correct_strict']:.0f} %", f"{100 * t['reg_correct_mirror']:.0f} %",
          t["joint_median_mm_strict"], t["joint_median_mm_mirror"], t["joint_p90_mm_mirror"],
          f"{100 * t['joints_missing']:.0f} %", t["curve_mm_mirror"]] for t in table]))
    if phase_tables:
        md += ["", "## Each grid phase (all cases)", "",
               "The carve grid moved by a fraction of a voxel (`carve.margin_m`); the table above is over all phases.",
               ""]
        md.append(markdown_table(
            ["phase", "carve margin m", "method", "label acc strict", "reg. correct strict",
             "joint median mm (mirror-inv)", "joint p90 mm"],
            [[pt["grid_phase"], pt["carve_margin_m"], t["method"], f"{100 * t['label_acc_strict']:.1f} %",
              f"{100 * t['reg_correct_strict']:.0f} %", t["joint_median_mm_mirror"], t["joint_p90_mm_mirror"]]
             for pt in phase_tables for t in pt["table"] if t["pose_class"] == "all"]))
    md += ["", *[f"![{p.stem}]({p.name})" for p in plots], ""]
    # per joint, mirror-invariant, the method
    md += ["## Joint errors of the method by joint (mirror-invariant, mm)", ""]
    per = []
    for j in JOINTS:
        e = [r["joint_error_by_name"][j] for r in rows
             if r["method"] == METHOD and j in r.get("joint_error_by_name", {})]
        if e:
            per.append([j, len(e), float(np.median(e)), float(np.percentile(e, 90)), float(np.max(e))])
    md.append(markdown_table(["joint", "n", "median", "p90", "max"], per))
    md += ["", "## Cases where the method's registration is not correct (mirror-invariant)", ""]
    bad = [r for r in rows if r["method"] == METHOD and not r.get("reg_correct_mirror", False)]
    if bad:
        md.append(markdown_table(
            ["case", "class", "label acc mirror-inv", "message"],
            [[r["case"] + (f" (phase {r.get('grid_phase', 0)})" if phase_tables else ""), r["pose_class"],
              r.get("label_acc_mirror", float("nan")),
              str(r.get("message", ""))[:160].replace("|", "/")] for r in bad]))
    else:
        md.append("None.")
    md += ["", "## Every case (strict label accuracy; registration correct marked *)", ""]
    by_case: dict = {}
    for r in rows:
        key = f"{r['case']} (phase {r.get('grid_phase', 0)})" if phase_tables else r["case"]
        by_case.setdefault(key, {})[r["method"]] = r
    def cell(r):
        if r is None or "label_acc_strict" not in r:
            return "–"
        star = "*" if r.get("reg_correct_strict") else ""
        return f"{100 * float(r['label_acc_strict']):.0f} %{star}"
    md.append(markdown_table(
        ["case", "class", *methods, "chains found"],
        [[c, next(iter(d.values()))["pose_class"], *[cell(d.get(m)) for m in methods],
          d.get(METHOD, {}).get("n_segments", "–")] for c, d in by_case.items()]))
    md.append("")
    return "\n".join(md)


def run_suite(
    suite: Suite,
    out_dir: str | os.PathLike,
    config: Config | None = None,
    workers: int = 1,
    progress: bool = True,
    overwrite: bool = False,
    pictures: bool = False,
    baselines: Sequence[str] | None = None,
    grid_phases: int = 1,
) -> dict:
    """Run every case of ``suite``; write CSV, a markdown report and plots to ``out_dir``.

    Parameters
    ----------
    suite : Suite
    out_dir : path
        Written atomically: ``cases.csv`` (one row per case and method),
        ``by_class.csv``, ``report.md``, ``label_accuracy.png``,
        ``joint_error_cdf.png``, ``summary.json``, ``config.toml`` and, with
        ``pictures``, ``cases/<case>/`` with the method's per-frame outputs.
    config : Config, optional
        Base config; the suite's own overrides are applied on top.
    workers : int
        Processes (cases run in parallel).
    baselines : sequence of str, optional
        Default: the suite's.
    grid_phases : int
        Run every case on this many carve grids at different sub-voxel phases (:func:`phase_configs`); the
        by-class table is then over all of them (each row of ``cases.csv`` has its ``grid_phase``) and
        ``phase_tables`` holds each phase's own.

    Returns
    -------
    dict with ``table`` (by class), ``phase_tables``, ``rows``, ``wall_s``.
    """
    from tqdm import tqdm

    from . import report

    if workers < 1:
        raise EigenbodyError(f"--workers: expected a positive number, got {workers}")
    config = suite_config(suite, config)
    configs = phase_configs(config, grid_phases)
    baselines = tuple(suite.baselines if baselines is None else baselines)
    methods = (METHOD, *baselines)
    jobs = [(c, j) for j in range(grid_phases) for c in suite.cases]
    t0 = time.perf_counter()
    rows: list[dict] = []
    with atomic_output_dir(out_dir, overwrite=overwrite) as tmp:
        pics = str(tmp / "cases") if pictures else None
        bar = tqdm(total=len(jobs), desc=f"suite {suite.name}", unit="case", disable=not progress)
        if workers == 1:
            _init(configs)
            for case, j in jobs:
                rows += _job(case, baselines, pics, j)
                bar.update(1)
        else:
            import multiprocessing as mp

            with ProcessPoolExecutor(min(workers, len(jobs)), mp_context=mp.get_context("spawn"),
                                     initializer=_init, initargs=(configs,)) as pool:
                futs = [pool.submit(_job, c, baselines, pics, j) for c, j in jobs]
                for f in as_completed(futs):
                    rows += f.result()
                    bar.update(1)
        bar.close()
        order = {c.case_id: i for i, c in enumerate(suite.cases)}
        rows.sort(key=lambda r: (r.get("grid_phase", 0), order[r["case"]], methods.index(r["method"])))
        wall = time.perf_counter() - t0
        table = class_table(rows, methods)
        phase_tables = [{"grid_phase": j, "carve_margin_m": float(configs[j]["carve"].margin_m),
                         "table": class_table([r for r in rows if r.get("grid_phase", 0) == j], methods)}
                        for j in range(grid_phases)] if grid_phases > 1 else []
        csv_rows = [{k: v for k, v in r.items() if not isinstance(v, list | dict)} for r in rows]
        report.write_csv(tmp / "cases.csv", csv_rows)
        report.write_csv(tmp / "by_class.csv", table)
        classes = [c for c in POSE_CLASSES if any(r["pose_class"] == c for r in rows)]
        plots = report.plot_suite(rows, methods, classes, tmp)
        (tmp / "report.md").write_text(_markdown(suite, table, rows, methods, wall, workers, plots, phase_tables))
        (tmp / "config.toml").write_text(dump_config(config))
        from .pipeline import write_json

        errors = [r for r in rows if "traceback" in r]
        write_json(tmp / "summary.json", {
            "suite": suite.name, "source": suite.source, "n_cases": len(suite.cases),
            "methods": list(methods), "wall_s": wall, "workers": workers,
            "table": table, "grid_phases": grid_phases, "phase_tables": phase_tables,
            "config": config_to_dict(config),
            "errors": [{"case": r["case"], "method": r["method"], "message": r["message"],
                        "traceback": r["traceback"]} for r in errors],
        })
    return {"table": table, "phase_tables": phase_tables, "rows": rows, "wall_s": wall, "methods": methods,
            "errors": len(errors)}


def rows_as_json(rows: Sequence[Mapping]) -> str:
    return json.dumps(list(rows), default=str)
