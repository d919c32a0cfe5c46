"""Regression against known poses: the quick suite, checked against measured expectations.

``regression_quick.json`` holds, per case of the quick suite, what the method
achieved when the expectations were measured (``measured``) and the bounds
checked here: the registration is correct (only where it was), the strict
voxel label accuracy stays above a floor and the median joint error below a
ceiling, each the measured figure with a small margin. A change that improves
them tightens them. A bound is loosened only for a change shown better on the
standard suite, with the case, the old and new bound and the evidence written in
the file's ``loosened`` list (never silently).
"""

import csv
import json
import math
from pathlib import Path

import pytest

from eigenbody.cli import main

EXPECT = json.loads((Path(__file__).with_name("regression_quick.json")).read_text())


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("eval") / "quick"
    code = main(["eval", "--suite", "quick", "--out", str(out), "--workers", "2", "--no-progress"])
    with (out / "cases.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    return code, out, rows


def _num(v):
    return float(v) if v not in ("", None) else math.nan


def test_quick_eval_writes_table_csv_report_and_plots(quick):
    code, out, rows = quick
    assert code == 0
    for name in ("cases.csv", "by_class.csv", "report.md", "label_accuracy.png",
                 "joint_error_cdf.png", "summary.json", "config.toml"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    methods = {r["method"] for r in rows}
    assert methods == {"eigenbody", "kmeans", "geodesic"}
    # every method is scored on every case, the same way
    cases = {r["case"] for r in rows}
    for m in methods:
        assert {r["case"] for r in rows if r["method"] == m} == cases
        for r in rows:
            if r["method"] == m:
                assert 0.0 <= _num(r["label_acc_strict"]) <= _num(r["label_acc_mirror"]) <= 1.0
    report = (out / "report.md").read_text()
    assert "## By pose class" in report and "| eigenbody | open |" in report


def test_expectations_cover_the_quick_suite(quick):
    _, _, rows = quick
    assert {r["case"] for r in rows} == set(EXPECT["cases"])


@pytest.mark.parametrize("case", sorted(EXPECT["cases"]))
def test_known_pose_meets_its_expectation(quick, case):
    _, _, rows = quick
    (row,) = [r for r in rows if r["case"] == case and r["method"] == "eigenbody"]
    exp = EXPECT["cases"][case]
    acc = _num(row["label_acc_strict"])
    assert acc >= exp["label_accuracy_min"], f"{case}: label accuracy {acc:.3f} < floor"
    if exp["registration_correct"]:
        assert row["reg_correct_strict"] == "True", f"{case}: registration no longer correct"
    if exp["joint_median_mm_max"] is not None:  # None: no joint was estimated when measured
        med = _num(row["joint_median_mm_strict"])
        assert med <= exp["joint_median_mm_max"], f"{case}: median joint error {med:.1f} mm > ceiling"
