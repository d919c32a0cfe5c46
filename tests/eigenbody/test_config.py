"""Config: options and files generated from parameters dataclasses."""

import argparse
import json
from dataclasses import dataclass

import pytest

from capture import EigenbodyError
from eigenbody import config as cfg


@dataclass(frozen=True)
class ToyParams:
    """Parameters of a toy stage (only for testing the config machinery).

    Parameters
    ----------
    voxel_size_m : float
        Edge of a voxel in metres.
    n_dims : int
        Number of dimensions.
    method : str
        Which method.
    clean : bool
        Clean up afterwards.
    bounds_m : tuple of float, optional
        Explicit bounds.
    """

    voxel_size_m: float = 0.02
    n_dims: int = 6
    method: str = "auto"
    clean: bool = True
    bounds_m: tuple[float, ...] | None = None


SECTIONS = {"toy": ToyParams, "pipeline": cfg.PipelineParams}


def _parse(argv):
    p = argparse.ArgumentParser()
    cfg.add_config_arguments(p, SECTIONS)
    return cfg.config_from_args(p.parse_args(argv), SECTIONS), p


def test_defaults_come_from_the_dataclass():
    c, _ = _parse([])
    assert c["toy"] == ToyParams()
    assert c.pipeline == cfg.PipelineParams()


def test_options_generated_from_fields_with_help():
    _, p = _parse([])
    text = p.format_help()
    assert "--toy.voxel-size-m" in text and "Edge of a voxel in metres." in text
    assert "default 0.02" in text
    assert "--no-toy.clean" in text


def test_command_line_overrides_with_types():
    c, _ = _parse(["--toy.voxel-size-m", "0.03", "--toy.n-dims", "8", "--no-toy.clean",
                   "--toy.bounds-m=-1,-1,0,1,1,2"])
    assert c.toy.voxel_size_m == 0.03 and isinstance(c.toy.n_dims, int) and c.toy.n_dims == 8
    assert c.toy.clean is False
    assert c.toy.bounds_m == (-1.0, -1.0, 0.0, 1.0, 1.0, 2.0)


def test_toml_and_json_files_and_precedence(tmp_path):
    t = tmp_path / "c.toml"
    t.write_text('[toy]\nvoxel_size_m = 0.05\nmethod = "dense"\n[pipeline]\npictures = false\n')
    c, _ = _parse(["--config", str(t), "--toy.voxel-size-m", "0.04"])
    assert c.toy.voxel_size_m == 0.04  # command line wins
    assert c.toy.method == "dense" and c.pipeline.pictures is False
    j = tmp_path / "c.json"
    j.write_text(json.dumps({"toy": {"n-dims": 4}}))
    c, _ = _parse(["--config", str(j)])
    assert c.toy.n_dims == 4


def test_dump_round_trips_through_toml(tmp_path):
    c, _ = _parse(["--toy.n-dims", "9", "--toy.bounds-m", "0,0,0,1,1,1"])
    path = tmp_path / "dump.toml"
    path.write_text(cfg.dump_config(c))
    back = cfg.apply_overrides(cfg.default_config(SECTIONS), cfg.load_config_file(path), str(path))
    assert back.toy == c.toy and back.pipeline == c.pipeline
    assert json.loads(cfg.dump_config(c, "json"))["toy"]["n_dims"] == 9


@pytest.mark.parametrize(
    "text, match",
    [
        ('[toy]\nvoxel_sise_m = 0.05\n', r"c\.toml: unknown key 'voxel_sise_m' in section \[toy\]"),
        ('[carv]\nx = 1\n', r"c\.toml: unknown config section 'carv'"),
        ('[toy]\nn_dims = "six"\n', r"c\.toml: \[toy\] n_dims: expected int, got 'six'"),
        ('[toy]\nn_dims = 6.5\n', r"expected int"),
        ('toy = 3\n', r"section 'toy' must be a table"),
        ('[toy\n', r"c\.toml: not valid TOML"),
    ],
)
def test_bad_config_files_name_file_and_key(tmp_path, text, match):
    path = tmp_path / "c.toml"
    path.write_text(text)
    with pytest.raises(EigenbodyError, match=match):
        _parse(["--config", str(path)])


def test_bad_option_value_and_missing_or_unknown_file(tmp_path):
    with pytest.raises(EigenbodyError, match=r"command line: \[toy\] voxel_size_m: expected float"):
        _parse(["--toy.voxel-size-m", "big"])
    with pytest.raises(EigenbodyError, match="config file not found"):
        _parse(["--config", str(tmp_path / "nope.toml")])
    (tmp_path / "c.yaml").write_text("x: 1")
    with pytest.raises(EigenbodyError, match=r"must end in \.json or \.toml"):
        _parse(["--config", str(tmp_path / "c.yaml")])


def test_real_stage_sections_have_options():
    sections = cfg.stage_sections()
    p = argparse.ArgumentParser()
    cfg.add_config_arguments(p, sections)
    c = cfg.config_from_args(p.parse_args([]), sections)
    for name, cls in sections.items():
        assert c[name] == cls()
