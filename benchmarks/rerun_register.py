"""Register-only re-runs on cached segmentations of a suite.

Changing a ``RegisterParams`` field and re-running ``eigenbody eval`` redoes
synth, carving and segmentation for every case, which takes most of the time
and none of which the change touches. This tool caches what register needs
once per case and then re-runs register and the scoring, for several register
variants side by side.

``cache`` runs every case of a suite through the same code as ``eigenbody
eval`` (``eigenbody.evaluation``'s case synthesis, ``eigenbody.pipeline.run_frame``:
clean silhouettes, carve, spur pruning, segment, register) and writes, into
``--out`` (atomically), one ``cases/<case>.npz`` per case (the carved grid, the
pruned voxels, the segmentation record, the truth labels and joints of the
carved voxels, the truth as JSON) and ``manifest.json`` (the commit and the
working tree's changed files, the suite and its cases, the stage parameters
given and in effect, and each case's scores at cache time). Stage options are
those of ``eigenbody eval`` (``--no-segment.extend-chains``, ``--carve.voxel-size-m
0.03``, ``--config FILE``)::

    python benchmarks/rerun_register.py cache --suite standard --out /tmp/cache-std --workers 2
    python benchmarks/rerun_register.py cache --suite standard --out /tmp/cache-noext --no-segment.extend-chains

``run`` re-runs ``register.register`` -> ``pipeline.labels_of_grid`` ->
``scoring.score`` on every cached case for each variant and prints the
``eigenbody eval`` class table (strict label accuracy, registrations correct,
mirror-invariant joint median and p90 over all joints of the class) of every
variant beside ``base``, then the cases whose strict label accuracy changes by
more than ``--min-change`` (0.01) or whose correctness flips. ``base`` is
always first: the register parameters ``eigenbody eval`` would use now with
the options the cache was made with (the dataclass defaults unless a
``--register.*`` option or the suite's config changed them). A variant is
``NAME:field=value,field=value`` (``RegisterParams`` fields, ``-`` or ``_``;
values as on the command line)::

    python benchmarks/rerun_register.py run /tmp/cache-noext \
        rules:joint_scale_level_gain=1.043,bend_from_proximal_joint=true \
        [--cases 'clean-sit-*'] [--out DIR]

``--also CACHE`` (repeatable) runs base and every variant on further caches of
the same cases, in columns ``CACHE:variant`` (a segment departure off and on in one table, the
changes listed against the first cache's base); ``--joints`` adds a per-joint
median / p90 table::

    python benchmarks/rerun_register.py run /tmp/cache-std --also /tmp/cache-noext \
        bend:bend_from_proximal_joint=true --joints

On a cache made with the default parameters, ``base`` gives the figures of
``eigenbody eval`` with the same options exactly (per case and per class), as
long as register and the scoring have not changed since the cache was made;
``run`` checks this against the scores stored at cache time and says so.
"""

from __future__ import annotations

import argparse
import dataclasses
import fnmatch
import json
import os
import re
import subprocess
import sys
import time
import typing
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

from capture import EigenbodyError, atomic_output_dir

FORMAT = "eigenbody-register-cache"
VERSION = 1
_PACKAGES = ("capture", "carve", "segment", "register", "eigenbody", "synth")


# ------------------------------------------------------------------ records <-> arrays
def _hints(cls) -> dict:
    return typing.get_type_hints(cls, vars(sys.modules[cls.__module__]))


def _scalar(value, tp):
    """A 0-d array from the npz back to the field's Python type."""
    base = typing.get_origin(tp) or tp
    if base is bool:
        return bool(value)
    if base is int:
        return int(value)
    if base is float:
        return float(value)
    if base is str:
        return str(value)
    if base is tuple:
        return tuple(v.item() for v in np.asarray(value).ravel())
    return value


def _json_text(obj) -> np.ndarray:
    from eigenbody.pipeline import _clean, _json_default

    return np.asarray(json.dumps(_clean(obj), default=_json_default))


def segmentation_arrays(seg) -> dict[str, np.ndarray]:
    """A ``segment.Segmentation`` as flat arrays (keys ``seg.*``, ``eg.*``) for ``np.savez``.

    Every field of the record, its ``Segment`` s and its ``EndGraph`` is kept
    exactly (float64 stays float64); ``info`` is kept as JSON (register only
    copies it); ``core`` (the chains before the junction re-decision), when
    there is one, the same way under keys ``core.seg.*``, ``core.eg.*``.
    """
    import segment

    out: dict[str, np.ndarray] = {}
    for f in dataclasses.fields(segment.Segmentation):
        v = getattr(seg, f.name)
        if f.name == "core":
            out["seg.has_core"] = np.asarray(v is not None)
            if v is not None:
                out.update({f"core.{k}": a for k, a in segmentation_arrays(v).items()})
        elif f.name == "segments":
            out["seg.n_segments"] = np.asarray(len(v))
            for i, s in enumerate(v):
                for g in dataclasses.fields(segment.Segment):
                    out[f"seg.segments.{i}.{g.name}"] = np.asarray(getattr(s, g.name))
        elif f.name == "end_graph":
            conns = v.connections
            out["eg.n_connections"] = np.asarray(len(conns))
            for g in dataclasses.fields(segment.EndConnection):
                vals = [getattr(c, g.name) for c in conns]
                if g.name in ("a", "b"):
                    out[f"eg.{g.name}"] = np.asarray([(e.segment_id, e.end) for e in vals],
                                                     np.int64).reshape(-1, 2)
                else:
                    out[f"eg.{g.name}"] = np.asarray(vals, np.float64)
            out["eg.breakable"] = np.asarray(v.breakable, bool)
        elif f.name == "info":
            out["seg.info_json"] = _json_text(v)
        else:
            out[f"seg.{f.name}"] = np.asarray(v)
    return out


def segmentation_from_arrays(d, prefix: str = "") -> object:
    """The inverse of :func:`segmentation_arrays` (``d``: an open npz or a dict)."""
    import segment

    if prefix:
        d = {k[len(prefix):]: d[k] for k in d.keys() if k.startswith(prefix)}

    seg_hints = _hints(segment.Segment)
    segments = []
    for i in range(int(d["seg.n_segments"])):
        kw = {}
        for g in dataclasses.fields(segment.Segment):
            a = d[f"seg.segments.{i}.{g.name}"]
            kw[g.name] = a if a.ndim else _scalar(a, seg_hints[g.name])
        segments.append(segment.Segment(**kw))
    conns = []
    n = int(d["eg.n_connections"])
    for k in range(n):
        kw = {}
        for g in dataclasses.fields(segment.EndConnection):
            a = d[f"eg.{g.name}"]
            kw[g.name] = (segment.ChainEnd(int(a[k, 0]), int(a[k, 1])) if g.name in ("a", "b")
                          else float(a[k]))
        conns.append(segment.EndConnection(**kw))
    graph = segment.EndGraph(tuple(conns), tuple(bool(b) for b in d["eg.breakable"]))
    hints = _hints(segment.Segmentation)
    kw = {}
    for f in dataclasses.fields(segment.Segmentation):
        if f.name == "segments":
            kw[f.name] = tuple(segments)
        elif f.name == "end_graph":
            kw[f.name] = graph
        elif f.name == "info":
            kw[f.name] = json.loads(str(d["seg.info_json"]))
        elif f.name == "core":
            has = "seg.has_core" in d and bool(d["seg.has_core"])
            kw[f.name] = segmentation_from_arrays(d, "core.") if has else None
        else:
            a = d[f"seg.{f.name}"]
            kw[f.name] = _scalar(a, hints[f.name]) if (a.ndim == 0 or f.name == "dropped_components") else a
    return segment.Segmentation(**kw)


# ------------------------------------------------------------------ cache
def _git_state() -> dict:
    """The commit and changed files of the checkout the stage packages are imported from."""
    import segment

    repo = Path(segment.__file__).resolve().parents[1]

    def git(*args):
        return subprocess.run(["git", *args], cwd=repo, capture_output=True, text=True,
                              check=True).stdout.rstrip("\n")

    try:
        changed = [ln[3:] for ln in git("status", "--porcelain", "--", *_PACKAGES).splitlines()]
        return {"commit": git("rev-parse", "HEAD"), "changed_files": changed, "source": str(repo)}
    except (OSError, subprocess.CalledProcessError):
        return {"commit": "unknown (not a git checkout)", "changed_files": [], "source": str(repo)}


def _flat(config_dict: dict) -> dict[tuple[str, str], object]:
    return {(s, k): v for s, t in config_dict.items() for k, v in t.items()}


def _given(config) -> dict[str, dict]:
    """The stage parameters that differ from the dataclass defaults, {section: {field: value}}."""
    from eigenbody.config import config_to_dict, default_config

    now, dflt = _flat(config_to_dict(config)), _flat(config_to_dict(default_config()))
    out: dict[str, dict] = {}
    for (s, k), v in now.items():
        if dflt.get((s, k), object()) != v:
            out.setdefault(s, {})[k] = v
    return out


_W: dict = {}


def _init(config) -> None:
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    from eigenbody.pipeline import load_model

    _W["config"] = config
    _W["model"] = load_model(config["pipeline"].model)


def _cache_case(case, cases_dir: str) -> dict:
    """Synthesise, carve, segment (and register, as eval does) one case; write its npz."""
    import synth
    from eigenbody.evaluation import METHOD, _score_row, _synth_case
    from eigenbody.pipeline import run_frame
    from eigenbody.scoring import score_frame

    config, model = _W["config"], _W["model"]
    meta = {"case": case.case_id, "block": case.block, "pose": case.pose,
            "pose_class": case.pose_class, "subject": case.subject, "seed": case.seed}
    try:
        t0 = time.perf_counter()
        cap, heading = _synth_case(case)
        t_synth = time.perf_counter() - t0
        frame = cap.frame(0)
        res = run_frame(cap.rig, frame, config, model)
        reg = res.registration if res.ok else None
        fs = score_frame(res.points_world, res.labels, reg, frame.truth)
        row = _score_row(case, METHOD, fs, res.ok, res.message, {"synth": t_synth, **res.timings_s})
        body = synth.body_from_truth(frame.truth)
        pts = np.asarray(res.points_world, np.float64).reshape(-1, 3)
        truth_labels = np.asarray(body.label_points(pts), np.uint8) if len(pts) else np.zeros(0, np.uint8)
        names = sorted(body.joints_world)
        arrays = {
            "stage": np.asarray(res.stage), "message": np.asarray(res.message),
            "heading_deg": np.asarray(heading),
            "has_grid": np.asarray(res.grid is not None),
            "points_world": pts, "truth_labels": truth_labels,
            "truth_joint_names": np.asarray(names),
            "truth_joints_world": np.asarray([body.joints_world[j] for j in names], np.float64).reshape(-1, 3),
            "truth_json": _json_text(frame.truth),
            "has_pruned": np.asarray(res.pruned is not None),
            "has_segmentation": np.asarray(res.segmentation is not None),
        }
        if res.grid is not None:
            arrays.update({"grid.origin_m": np.asarray(res.grid.origin_m, np.float64),
                           "grid.voxel_size_m": np.asarray(res.grid.voxel_size_m, np.float64),
                           "grid.occupancy": np.asarray(res.grid.occupancy, bool)})
        if res.pruned is not None:
            arrays["pruned"] = np.asarray(res.pruned, bool)
        if res.segmentation is not None:
            arrays.update(segmentation_arrays(res.segmentation))
        np.savez_compressed(Path(cases_dir) / f"{case.case_id}.npz", **arrays)
        meta.update(stage=res.stage, ok=bool(res.ok), heading_deg=heading,
                    n_segments=len(res.segmentation.segments) if res.segmentation is not None else 0,
                    row=_row_for_json(row))
    except Exception as exc:  # recorded, the suite goes on (as eval does)
        import traceback

        meta.update(stage="error", ok=False, message=f"error: {type(exc).__name__}: {exc}",
                    traceback=traceback.format_exc())
    return meta


def _row_for_json(row: dict) -> dict:
    from eigenbody.pipeline import _clean

    return _clean({k: v for k, v in row.items() if not k.startswith("time_")})


def cache_suite(suite_name: str, out_dir, config, workers: int = 1, progress: bool = True,
                overwrite: bool = False, cases: str | None = None) -> dict:
    """Cache every case (or those matching ``cases``, fnmatch) of a suite into ``out_dir``."""
    from tqdm import tqdm

    from eigenbody.config import config_to_dict
    from eigenbody.evaluation import load_suite, suite_config

    if workers < 1:
        raise EigenbodyError(f"--workers: expected a positive number, got {workers}")
    suite = load_suite(suite_name)
    given = _given(config)
    config = suite_config(suite, config)
    todo = [c for c in suite.cases if cases is None or fnmatch.fnmatch(c.case_id, cases)]
    if not todo:
        raise EigenbodyError(f"--cases: {cases!r} matches none of the suite's cases "
                             f"({', '.join(c.case_id for c in suite.cases[:5])}, ...)")
    t0 = time.perf_counter()
    metas: dict[str, dict] = {}
    with atomic_output_dir(out_dir, overwrite=overwrite) as tmp:
        cases_dir = tmp / "cases"
        cases_dir.mkdir()
        bar = tqdm(total=len(todo), desc=f"cache {suite.name}", unit="case", disable=not progress)
        if workers == 1:
            _init(config)
            for c in todo:
                metas[c.case_id] = _cache_case(c, str(cases_dir))
                bar.update(1)
        else:
            import multiprocessing as mp

            with ProcessPoolExecutor(min(workers, len(todo)), mp_context=mp.get_context("spawn"),
                                     initializer=_init, initargs=(config,)) as pool:
                futs = [pool.submit(_cache_case, c, str(cases_dir)) for c in todo]
                for f in as_completed(futs):
                    m = f.result()
                    metas[m["case"]] = m
                    bar.update(1)
        bar.close()
        manifest = {
            "format": FORMAT, "version": VERSION,
            "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            **_git_state(),
            "suite": {"name": suite.name, "source": suite.source, "config": suite.config},
            "given": given, "config": config_to_dict(config),
            "wall_s": time.perf_counter() - t0,
            "cases": [metas[c.case_id] for c in todo],
        }
        (tmp / "manifest.json").write_text(json.dumps(manifest, indent=1) + "\n")
    return manifest


# ------------------------------------------------------------------ run
@dataclasses.dataclass(frozen=True)
class CachedCase:
    """One cached case, as register and the scoring need it."""

    meta: dict
    case: object  # eigenbody.evaluation.Case
    stage: str
    message: str
    grid: object | None
    pruned: np.ndarray | None
    segmentation: object | None
    points_world: np.ndarray
    truth_labels: np.ndarray
    truth_joints_world: dict


def read_manifest(cache_dir) -> dict:
    path = Path(cache_dir) / "manifest.json"
    if not path.is_file():
        raise EigenbodyError(f"{cache_dir}: not a register cache (no manifest.json; make one with "
                             "'rerun_register.py cache --suite ... --out DIR')")
    m = json.loads(path.read_text())
    if m.get("format") != FORMAT or int(m.get("version", -1)) != VERSION:
        raise EigenbodyError(f"{path}: expected format {FORMAT!r} version {VERSION}, got "
                             f"{m.get('format')!r} version {m.get('version')!r}")
    return m


def load_cache(cache_dir, cases: str | None = None) -> tuple[dict, list[CachedCase]]:
    """The manifest and the cached cases (those matching ``cases``, fnmatch) of a cache folder."""
    import carve
    from eigenbody.evaluation import Case

    manifest = read_manifest(cache_dir)
    out = []
    for meta in manifest["cases"]:
        if cases is not None and not fnmatch.fnmatch(meta["case"], cases):
            continue
        case = Case(case_id=meta["case"], block=meta["block"], pose=meta["pose"],
                    pose_class=meta["pose_class"], subject=int(meta["subject"]), rig={}, noise=None,
                    seed=int(meta["seed"]))
        if meta["stage"] == "error":
            out.append(CachedCase(meta, case, "error", meta["message"], None, None, None,
                                  np.zeros((0, 3)), np.zeros(0, np.uint8), {}))
            continue
        path = Path(cache_dir) / "cases" / f"{meta['case']}.npz"
        if not path.is_file():
            raise EigenbodyError(f"{path}: listed in the manifest but missing")
        with np.load(path, allow_pickle=False) as d:
            grid = (carve.VoxelGrid(d["grid.origin_m"], float(d["grid.voxel_size_m"]), d["grid.occupancy"])
                    if bool(d["has_grid"]) else None)
            seg = segmentation_from_arrays(d) if bool(d["has_segmentation"]) else None
            out.append(CachedCase(
                meta, case, str(d["stage"]), str(d["message"]), grid,
                d["pruned"] if bool(d["has_pruned"]) else None, seg, d["points_world"],
                d["truth_labels"],
                {str(n): p for n, p in zip(d["truth_joint_names"], d["truth_joints_world"], strict=True)},
            ))
    if not out:
        raise EigenbodyError(f"--cases: {cases!r} matches none of the cached cases")
    return manifest, out


def base_register_params(manifest: dict):
    """``RegisterParams`` as ``eigenbody eval`` would use them now with the cache's options.

    The dataclass defaults of the working tree, then the register parameters
    given when the cache was made (``--register.*``, ``--config``), then the
    suite's own config, in eval's order.
    """
    from eigenbody.config import apply_overrides, default_config

    config = default_config()
    given = manifest.get("given", {}).get("register")
    if given:
        config = apply_overrides(config, {"register": given}, "cache manifest (--register options)")
    suite_reg = manifest.get("suite", {}).get("config", {}).get("register")
    if suite_reg:
        config = apply_overrides(config, {"register": suite_reg}, "suite config")
    return config["register"]


_ITEM = re.compile(r",(?=\s*[A-Za-z_][\w\-]*\s*=)")


def parse_variant(text: str, base) -> tuple[str, object, dict]:
    """``NAME:field=value,field=value`` -> (name, RegisterParams, {field: value}).

    Values are read as ``eigenbody``'s options read them (``true``/``false``,
    numbers, ``a,b`` for tuples); an unknown field, a segment field or a bad
    value is an ``EigenbodyError`` naming the variant and the field.
    """
    import segment
    from eigenbody.config import Config, apply_overrides

    name, sep, body = text.partition(":")
    name = name.strip()
    if not name or not re.fullmatch(r"[\w.\-+]+", name):
        raise EigenbodyError(f"variant {text!r}: expected NAME:field=value,field=value with a name of "
                             "letters, digits, '_', '-', '.', '+'")
    if name == "base":
        raise EigenbodyError(f"variant {text!r}: 'base' is reserved (the defaults, always run first)")
    changes: dict[str, str] = {}
    for item in (_ITEM.split(body) if body.strip() else []):
        key, eq, value = item.partition("=")
        key = key.strip().replace("-", "_")
        if not eq or not key:
            raise EigenbodyError(f"variant {name!r}: expected field=value, got {item!r}")
        changes[key] = value.strip()
    if not sep:
        raise EigenbodyError(f"variant {text!r}: expected NAME:field=value,... (no ':' found)")
    names = {f.name for f in dataclasses.fields(type(base))}
    seg_names = {f.name for f in dataclasses.fields(segment.SegmentParams)}
    for key in changes:
        if key not in names and key in seg_names:
            raise EigenbodyError(
                f"variant {name!r}: {key!r} is a segment parameter; the cache holds segmentations made "
                f"once, so make another cache with 'cache ... --segment.{key.replace('_', '-')} VALUE'")
    cfg = apply_overrides(Config({"register": base}), {"register": changes}, f"variant {name!r}")
    return name, cfg["register"], changes


def rerun_case(cc: CachedCase, params, model) -> dict:
    """Register one cached case with ``params`` and score it as ``eigenbody eval`` does."""
    import register
    from eigenbody.evaluation import METHOD, _score_row
    from eigenbody.pipeline import labels_of_grid
    from eigenbody.scoring import score

    if cc.stage == "error" or cc.segmentation is None or cc.stage in ("carve", "segment"):
        if cc.stage == "error":
            from capture import JOINTS

            return {"case": cc.case.case_id, "block": cc.case.block, "pose": cc.case.pose,
                    "pose_class": cc.case.pose_class, "subject": cc.case.subject, "method": METHOD,
                    "ok": False, "message": cc.message, "label_acc_strict": 0.0, "label_acc_mirror": 0.0,
                    "reg_correct_strict": False, "reg_correct_mirror": False, "joints_missing": len(JOINTS)}
        empty = np.zeros(len(cc.points_world), np.uint8)
        fs = score(empty, cc.truth_labels, {}, cc.truth_joints_world, {}, ok=False)
        return _score_row(cc.case, METHOD, fs, False, cc.message, {})
    seg = cc.segmentation
    try:
        reg = register.register(seg, model, params)
    except Exception as exc:  # as eval records a crash: nothing found
        from capture import JOINTS

        return {"case": cc.case.case_id, "block": cc.case.block, "pose": cc.case.pose,
                "pose_class": cc.case.pose_class, "subject": cc.case.subject, "method": METHOD,
                "ok": False, "message": f"error: {type(exc).__name__}: {exc}",
                "label_acc_strict": 0.0, "label_acc_mirror": 0.0,
                "reg_correct_strict": False, "reg_correct_mirror": False, "joints_missing": len(JOINTS)}
    if reg.ok:
        _, labels = labels_of_grid(cc.grid, seg, reg, cc.pruned)
        fs = score(labels, cc.truth_labels, reg.joints_world, cc.truth_joints_world, reg.skeleton_world,
                   ok=True)
        message = reg.message
    else:
        empty = np.zeros(len(cc.points_world), np.uint8)
        fs = score(empty, cc.truth_labels, {}, cc.truth_joints_world, {}, ok=False)
        message = f"register: {reg.message}"
    return _score_row(cc.case, METHOD, fs, bool(reg.ok), message, {})


_COMPARED = ("label_acc_strict", "label_acc_mirror", "reg_correct_strict", "reg_correct_mirror",
             "joint_median_mm_mirror", "joint_p90_mm_mirror", "joint_errors_mm", "joints_missing")


def _same(a, b) -> bool:
    if isinstance(a, list) or isinstance(b, list):
        return len(a or []) == len(b or []) and all(_same(x, y) for x, y in zip(a or [], b or [], strict=True))
    if a is None or b is None:
        fa = a is None or (isinstance(a, float) and not np.isfinite(a))
        fb = b is None or (isinstance(b, float) and not np.isfinite(b))
        return fa and fb
    if isinstance(a, float) or isinstance(b, float):
        return (not np.isfinite(a) and not np.isfinite(b)) or float(a) == float(b)
    return a == b


def check_base(manifest: dict, cached: list[CachedCase], base_rows: list[dict], base_params) -> str:
    """Whether ``base`` reproduces the scores stored at cache time (one line)."""
    from eigenbody.config import Config, config_to_dict

    cache_reg = manifest["config"].get("register", {})
    now = config_to_dict(Config({"register": base_params}))["register"]
    differ_fields = sorted(k for k in set(cache_reg) | set(now) if cache_reg.get(k, object()) != now.get(k))
    diffs = []
    for cc, row in zip(cached, base_rows, strict=True):
        old = cc.meta.get("row")
        if old is None:
            continue
        new = _row_for_json(row)
        bad = [k for k in _COMPARED if not _same(old.get(k), new.get(k))]
        if bad:
            diffs.append(f"{cc.case.case_id} ({', '.join(bad)})")
    n = sum(cc.meta.get("row") is not None for cc in cached)
    head = ("base reproduces the cache-time pipeline scores on "
            f"{n - len(diffs)} of {n} cases")
    if differ_fields:
        head += (f" (NB: register parameters differ from the cache's: {', '.join(differ_fields)}; "
                 "a difference is then expected)")
    elif diffs:
        head += " (register or scoring changed since the cache was made, or the cache round trip is wrong)"
    if diffs:
        head += "; differing: " + "; ".join(diffs[:12]) + (" ..." if len(diffs) > 12 else "")
    return head + "."


def _cell(t: dict | None) -> str:
    if t is None:
        return "-"
    return (f"{100 * t['label_acc_strict']:.2f} / {100 * t['reg_correct_strict']:.0f} / "
            f"{t['joint_median_mm_mirror']:.1f} / {t['joint_p90_mm_mirror']:.1f}")


def format_variants_table(tables: dict[str, list[dict]]) -> str:
    """Per class, each variant's ``acc strict % / correct % / joint median / p90 mm`` side by side."""
    names = list(tables)
    classes = list(dict.fromkeys(t["pose_class"] for tab in tables.values() for t in tab))
    by = {v: {t["pose_class"]: t for t in tab} for v, tab in tables.items()}
    cells = [[c, str(next(t["n"] for tab in tables.values() for t in tab if t["pose_class"] == c)),
              *[_cell(by[v].get(c)) for v in names]] for c in classes]
    head = ["class", "n", *names]
    w = [max(len(r[i]) for r in [head, *cells]) for i in range(len(head))]
    lines = ["  ".join(h.ljust(w[i]) for i, h in enumerate(head)),
             "  ".join("-" * x for x in w)]
    lines += ["  ".join(r[i].ljust(w[i]) for i in range(len(r))) for r in cells]
    lines.append("(label accuracy strict % / registrations correct strict % / joint median / p90 mm, "
                 "mirror-invariant, over all joints of the class: the columns eigenbody eval prints)")
    return "\n".join(lines)


def _case_median(r: dict) -> float:
    e = r.get("joint_errors_mm") or []
    return float(np.median(e)) if e else float("nan")


def changed_cases(rows: dict[str, list[dict]], min_change: float = 0.01) -> list[str]:
    """Lines for the cases whose strict label accuracy moves by more than ``min_change`` from base,
    or whose strict correctness flips, in any variant."""
    names = list(rows)
    base = rows[names[0]]
    out = []
    for i, b in enumerate(base):
        moved = []
        for v in names[1:]:
            r = rows[v][i]
            d = float(r.get("label_acc_strict", 0.0)) - float(b.get("label_acc_strict", 0.0))
            if abs(d) > min_change or bool(r.get("reg_correct_strict")) != bool(b.get("reg_correct_strict")):
                moved.append(v)
        if not moved:
            continue

        def fmt(r):
            star = "*" if r.get("reg_correct_strict") else " "
            return f"{float(r.get('label_acc_strict', 0.0)):.3f}{star} {_case_median(r):6.1f}"

        out.append(f"{b['case']:<32} base {fmt(b)}   " + "   ".join(
            f"{v} {fmt(rows[v][i])} ({100 * (float(rows[v][i].get('label_acc_strict', 0.0)) - float(b.get('label_acc_strict', 0.0))):+.1f})"
            for v in moved))
    return out


def joint_table(rows: dict[str, list[dict]]) -> str:
    """Per joint, each variant's median / p90 error (mm, mirror-invariant) over all cases."""
    from capture import JOINTS

    names = list(rows)
    head = ["joint", *names]
    cells = []
    for j in JOINTS:
        row = [j]
        for v in names:
            e = [r["joint_error_by_name"][j] for r in rows[v] if j in (r.get("joint_error_by_name") or {})]
            row.append(f"{np.median(e):.1f} / {np.percentile(e, 90):.0f} ({len(e)})" if e else "-")
        cells.append(row)
    w = [max(len(r[i]) for r in [head, *cells]) for i in range(len(head))]
    out = ["  ".join(h.ljust(w[i]) for i, h in enumerate(head)), "  ".join("-" * x for x in w)]
    out += ["  ".join(r[i].ljust(w[i]) for i in range(len(r))) for r in cells]
    out.append("(per joint: median / p90 mm, mirror-invariant, over every case that estimated it (count))")
    return "\n".join(out)


def run_variants(cache_dir, variants: list[str], cases: str | None = None, progress: bool = True,
                 min_change: float = 0.01, out_dir=None, overwrite: bool = False,
                 also: list | None = None, joints: bool = False) -> dict:
    """Re-run register on a cache for ``base`` and each variant; print and return the tables.

    ``also``: further caches of the same cases (e.g. made with another segment
    parameter); each runs ``base`` and every variant too, its columns named
    ``<cache folder>:<variant>``, and the changed cases are listed against the
    first cache's ``base``. ``joints``: also the per-joint table (:func:`joint_table`).
    """
    from tqdm import tqdm

    from eigenbody import report
    from eigenbody.evaluation import METHOD, class_table
    from eigenbody.pipeline import load_model

    dirs = [cache_dir, *(also or [])]
    tags = [Path(d).resolve().name for d in dirs]
    if len(set(tags)) != len(tags):
        tags = [f"c{k}" for k in range(len(dirs))]
    runs = []  # (column name, params, changes, cache index)
    heads, checks = [], []
    loaded = []
    for k, d in enumerate(dirs):
        base = base_register_params(read_manifest(d))
        parsed = [("base", base, {})]
        for text in variants:  # checked before the cases are read
            name, params, changes = parse_variant(text, base)
            if name in {p[0] for p in parsed}:
                raise EigenbodyError(f"variant {name!r} given twice")
            parsed.append((name, params, changes))
        runs += [((f"{tags[k]}:{n}" if len(dirs) > 1 else n), prm, ch, k, n == "base") for n, prm, ch in parsed]
    for k, d in enumerate(dirs):
        manifest, cached = load_cache(d, cases)
        if k and [c.case.case_id for c in cached] != [c.case.case_id for c in loaded[0][1]]:
            raise EigenbodyError(f"--also {d}: its cases differ from those of {dirs[0]}")
        loaded.append((manifest, cached))
        heads.append(f"cache {d}{f' ({tags[k]})' if len(dirs) > 1 else ''}: suite {manifest['suite']['name']}, "
                     f"{len(cached)} cases, made at {manifest['commit'][:10]}"
                     + (f" (+ changes in {', '.join(manifest['changed_files'])})"
                        if manifest.get("changed_files") else "")
                     + (f"; given at cache time: {json.dumps(manifest['given'])}" if manifest.get("given") else ""))
    models = {}
    rows: dict[str, list[dict]] = {}
    tables: dict[str, list[dict]] = {}
    for name, params, _, k, is_base in runs:
        manifest, cached = loaded[k]
        mname = manifest["config"]["pipeline"]["model"]
        model = models.setdefault(mname, load_model(mname))
        t0 = time.perf_counter()
        rows[name] = [rerun_case(cc, params, model)
                      for cc in tqdm(cached, desc=name, unit="case", disable=not progress, leave=False)]
        tables[name] = class_table(rows[name], [METHOD])
        if progress:
            print(f"{name}: {len(cached)} cases in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
        if is_base:
            checks.append((f"{tags[k]}: " if len(dirs) > 1 else "")
                          + check_base(manifest, cached, rows[name], params))
    lines = [*heads, *[f"  {n}: {', '.join(f'{a}={b}' for a, b in ch.items())}"
                       for n, _, ch, k, _b in runs if ch and k == 0],
             "", format_variants_table(tables), "", *checks]
    if joints:
        lines += ["", joint_table(rows)]
    moved = changed_cases(rows, min_change)
    lines += ["", f"cases that change against {runs[0][0]} (strict label accuracy by > {100 * min_change:g} "
              "points, or correctness; acc, * = correct, case joint median mm):" if moved
              else f"no case changes by more than {100 * min_change:g} points or in correctness", *moved]
    text = "\n".join(lines)
    print(text)
    if out_dir is not None:
        with atomic_output_dir(out_dir, overwrite=overwrite) as tmp:
            flat = [{"variant": n, **{k: v for k, v in r.items() if not isinstance(v, list | dict)}}
                    for n, rs in rows.items() for r in rs]
            report.write_csv(tmp / "cases.csv", flat)
            report.write_csv(tmp / "by_class.csv", [{"variant": n, **t} for n, tab in tables.items() for t in tab])
            (tmp / "report.txt").write_text(text + "\n")
            (tmp / "variants.json").write_text(json.dumps(
                {n: {"cache": str(dirs[k]), "changes": ch} for n, _, ch, k, _b in runs}, indent=1) + "\n")
    return {"rows": rows, "tables": tables, "check": "\n".join(checks), "text": text}


# ------------------------------------------------------------------ command line
def _parser() -> argparse.ArgumentParser:
    from eigenbody.config import add_config_arguments

    p = argparse.ArgumentParser(prog="rerun_register.py", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    c = sub.add_parser("cache", help="synth -> carve -> segment every case of a suite once; store them")
    c.add_argument("--suite", default="standard", help="suite name (quick, standard) or a suite .json file")
    c.add_argument("--out", required=True, help="cache folder (written atomically)")
    c.add_argument("--workers", type=int, default=1, help="processes (default 1)")
    c.add_argument("--cases", default=None, help="only the cases whose id matches this pattern (fnmatch)")
    c.add_argument("--overwrite", action="store_true", help="replace an existing cache folder")
    c.add_argument("--no-progress", action="store_true")
    add_config_arguments(c)
    r = sub.add_parser("run", help="re-run register + scoring on a cache for base and each variant")
    r.add_argument("cache", help="cache folder made by 'cache'")
    r.add_argument("variants", nargs="*", metavar="NAME:field=value,...",
                   help="register variants (RegisterParams fields); 'base' (defaults) always runs first")
    r.add_argument("--cases", default=None, help="only the cases whose id matches this pattern (fnmatch)")
    r.add_argument("--min-change", type=float, default=0.01,
                   help="list cases whose strict label accuracy moves by more than this (default 0.01)")
    r.add_argument("--also", action="append", default=[], metavar="CACHE",
                   help="another cache of the same cases (e.g. made with --no-segment.extend-chains): base and "
                        "every variant run on it too, in columns CACHE:variant (repeatable)")
    r.add_argument("--joints", action="store_true", help="also print the per-joint table")
    r.add_argument("--out", default=None, help="also write cases.csv, by_class.csv, report.txt here")
    r.add_argument("--overwrite", action="store_true")
    r.add_argument("--no-progress", action="store_true")
    return p


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    args, extra = parser.parse_known_args(argv)
    # variants may come after options (run DIR --also D2 v1 v2): argparse leaves those over
    bad = [a for a in extra if a.startswith("-") or args.command != "run"]
    if bad:
        parser.error(f"unrecognized arguments: {' '.join(bad)}")
    if extra:
        args.variants = [*args.variants, *extra]
    try:
        if args.command == "cache":
            from eigenbody.config import config_from_args, dump_config

            config = config_from_args(args)
            if args.print_config:
                print(dump_config(config), end="")
                return 0
            m = cache_suite(args.suite, args.out, config, workers=args.workers,
                            progress=not args.no_progress, overwrite=args.overwrite, cases=args.cases)
            bad = [c["case"] for c in m["cases"] if c["stage"] == "error"]
            print(f"cached {len(m['cases'])} cases of {m['suite']['name']} in {m['wall_s']:.0f} s into "
                  f"{args.out} (commit {m['commit'][:10]}"
                  + (f", {len(m['changed_files'])} changed file(s)" if m["changed_files"] else "") + ")"
                  + (f"; {len(bad)} case(s) failed with an error: {', '.join(bad)}" if bad else ""))
            return 1 if bad else 0
        if args.min_change < 0:
            raise EigenbodyError(f"--min-change: expected a number >= 0, got {args.min_change}")
        run_variants(args.cache, args.variants, cases=args.cases, progress=not args.no_progress,
                     min_change=args.min_change, out_dir=args.out, overwrite=args.overwrite,
                     also=args.also, joints=args.joints)
        return 0
    except EigenbodyError as exc:
        print(f"rerun_register.py: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
