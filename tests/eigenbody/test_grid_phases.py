"""``eigenbody eval --grid-phases N``: every case carved on N grids at different sub-voxel phases."""

import csv
import json

import pytest

from capture import EigenbodyError
from eigenbody.cli import main
from eigenbody.config import default_config
from eigenbody.evaluation import phase_configs


def test_phase_configs_move_the_carve_margin_by_fractions_of_a_voxel():
    base = default_config()
    configs = phase_configs(base, 4)
    vs, m0 = base["carve"].voxel_size_m, base["carve"].margin_m
    assert [c["carve"].margin_m for c in configs] == pytest.approx([m0 + j * vs / 4 for j in range(4)])
    assert configs[0]["carve"] == base["carve"]
    # nothing but the carve margin changes
    for c in configs:
        assert all(c[k] == base[k] for k in base if k != "carve")
        assert c["carve"].voxel_size_m == vs
    for bad in (0, -1, 1.5):
        with pytest.raises(EigenbodyError, match="--grid-phases"):
            phase_configs(base, bad)


def test_eval_at_two_grid_phases_scores_each_case_on_both(tmp_path):
    suite = {"name": "one", "seed": 7, "baselines": [], "blocks": [
        {"name": "clean", "poses": ["t_pose"], "subjects": [1],
         "rig": {"n_cameras": 8, "width": 320, "height": 240}, "noise": None}]}
    path = tmp_path / "one.json"
    path.write_text(json.dumps(suite))
    out = tmp_path / "eval"
    assert main(["eval", "--suite", str(path), "--out", str(out), "--workers", "1", "--no-progress",
                 "--grid-phases", "2"]) == 0
    with (out / "cases.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [(r["case"], r["grid_phase"]) for r in rows] == [("clean-t_pose-s1", "0"), ("clean-t_pose-s1", "1")]
    assert float(rows[1]["carve_margin_m"]) == pytest.approx(float(rows[0]["carve_margin_m"]) + 0.01)
    # the two carves differ (the grid moved), and both are scored
    assert rows[0]["n_voxels"] != rows[1]["n_voxels"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["grid_phases"] == 2 and len(summary["phase_tables"]) == 2
    (all0,) = [t for t in summary["phase_tables"][0]["table"] if t["pose_class"] == "all"]
    assert all0["label_acc_strict"] == pytest.approx(float(rows[0]["label_acc_strict"]))
    assert "## Each grid phase" in (out / "report.md").read_text()
