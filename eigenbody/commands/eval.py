"""``eigenbody eval --suite quick|standard|heldout --out DIR``: score the method and the baselines."""

from __future__ import annotations

import argparse
import os

NAME = "eval"
HELP = "run a seeded synthetic suite and score the method against the baselines"
DESCRIPTION = (
    "Synthesise every case of a suite (poses x subjects x rigs, eigenbody/suites/*.json), run "
    "the pipeline and the baselines on it, score them against the truth, print a table by pose "
    "class and write cases.csv, by_class.csv, report.md and plots into --out. Stage parameters "
    "can be changed as in 'eigenbody run'."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    from eigenbody.config import add_config_arguments

    p.add_argument("--suite", default="quick",
                   help="suite name (quick, standard, heldout) or a suite .json file (default: quick)")
    p.add_argument("--out", help="output folder (written atomically)")
    p.add_argument("--workers", type=int, default=None,
                   help="processes running cases in parallel (default: the number of CPU cores)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing output folder")
    p.add_argument("--pictures", action="store_true",
                   help="also write each case's pictures and files (cases/<case>/)")
    p.add_argument("--no-baselines", action="store_true", help="score the method only")
    p.add_argument("--grid-phases", type=int, default=1, metavar="N",
                   help="run every case on N carve grids moved by 1/N of a voxel each (carve.margin_m) and score "
                        "over all of them: a suite's figures at one grid phase can be far from another's "
                        "(default 1: the suite's own grid)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_config_arguments(p)


def run(args: argparse.Namespace) -> int:
    from capture import EigenbodyError
    from eigenbody.config import config_from_args, dump_config
    from eigenbody.evaluation import format_class_table, load_suite, run_suite, suite_config

    suite = load_suite(args.suite)
    config = config_from_args(args)
    if args.print_config:
        print(dump_config(suite_config(suite, config)), end="")
        return 0
    if not args.out:
        raise EigenbodyError("eval: --out DIR is required")
    workers = args.workers if args.workers is not None else (os.cpu_count() or 1)
    phases = f" at {args.grid_phases} grid phases" if args.grid_phases > 1 else ""
    print(f"suite {suite.name}: {len(suite.cases)} cases{phases}, {workers} worker(s)")
    res = run_suite(suite, args.out, config, workers=workers, progress=not args.no_progress,
                    overwrite=args.overwrite, pictures=args.pictures,
                    baselines=() if args.no_baselines else None, grid_phases=args.grid_phases)
    print(format_class_table(res["table"]))
    for pt in res["phase_tables"]:
        (row,) = [t for t in pt["table"] if t["method"] == "eigenbody" and t["pose_class"] == "all"]
        print(f"  phase {pt['grid_phase']} (carve margin {pt['carve_margin_m']:.4f} m): eigenbody all "
              f"{100 * row['label_acc_strict']:.1f} % / {100 * row['reg_correct_strict']:.0f} % correct / "
              f"joint median {row['joint_median_mm_mirror']:.1f} mm")
    print(f"{len(suite.cases)} cases{phases} in {res['wall_s']:.0f} s; report: {os.path.join(args.out, 'report.md')}")
    if res["errors"]:
        print(f"{res['errors']} case(s) failed with an error (tracebacks in summary.json)")
        return 1
    return 0
