"""The run/eval/demo command lines: options from the dataclasses, one-line errors, exit 2."""

import tomllib

import pytest

from eigenbody.cli import main


def _one_line_error(capsys, argv, *needles):
    code = main(argv)
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1, err
    assert err.startswith("eigenbody: error:")
    for n in needles:
        assert n in err, err
    return err


def test_print_config_shows_dataclass_defaults(capsys):
    import carve
    import register
    import segment

    assert main(["run", "--print-config"]) == 0
    cfg = tomllib.loads(capsys.readouterr().out)
    assert cfg["carve"]["voxel_size_m"] == carve.CarveParams().voxel_size_m
    assert cfg["segment"]["n_dims"] == segment.SegmentParams().n_dims
    assert set(cfg["register"]) <= {f for f in register.RegisterParams.__dataclass_fields__}
    assert cfg["pipeline"]["model"] == "human"


def test_options_override_and_reach_the_config(capsys, tmp_path):
    path = tmp_path / "c.toml"
    path.write_text("[carve]\nvoxel_size_m = 0.05\n[segment]\nn_dims = 5\n")
    assert main(["run", "--print-config", "--config", str(path), "--segment.n-dims", "7"]) == 0
    cfg = tomllib.loads(capsys.readouterr().out)
    assert cfg["carve"]["voxel_size_m"] == 0.05
    assert cfg["segment"]["n_dims"] == 7


def test_help_lists_stage_options(capsys):
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    out = capsys.readouterr().out
    for opt in ("--carve.voxel-size-m", "--segment.n-dims", "--register.", "--pipeline.model"):
        assert opt in out


def test_unknown_config_key_is_one_line_exit_2(capsys, tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[carve]\nvoxel_sise_m = 0.05\n")
    _one_line_error(capsys, ["run", "--print-config", "--config", str(path)], "bad.toml",
                    "voxel_sise_m")


def test_bad_option_value_is_one_line_exit_2(capsys):
    _one_line_error(capsys, ["run", "--print-config", "--segment.n-dims", "six"], "n_dims")


def test_missing_capture_is_one_line_exit_2(capsys, tmp_path):
    _one_line_error(capsys, ["run", str(tmp_path / "nope"), "--out", str(tmp_path / "o")], "nope")


def test_unknown_suite_is_one_line_exit_2(capsys, tmp_path):
    _one_line_error(capsys, ["eval", "--suite", "huge", "--out", str(tmp_path / "o")], "huge")


def test_demo_refuses_existing_output_without_overwrite(capsys, tmp_path):
    out = tmp_path / "demo"
    out.mkdir()
    (out / "keep.txt").write_text("x")
    _one_line_error(capsys, ["demo", "--out", str(out)], "--overwrite")
    assert (out / "keep.txt").read_text() == "x"


def test_config_command_dumps_json_and_checks_files(capsys, tmp_path):
    import json

    import carve

    assert main(["config", "--dump", "--format", "json", "--carve.tolerance", "1"]) == 0
    cfg = json.loads(capsys.readouterr().out)
    assert cfg["carve"]["tolerance"] == 1
    assert cfg["carve"]["voxel_size_m"] == carve.CarveParams().voxel_size_m
    bad = tmp_path / "bad.json"
    bad.write_text('{"segment": {"n_dimz": 3}}')
    _one_line_error(capsys, ["config", "--config", str(bad)], "bad.json", "n_dimz")
