"""Body models: the shipped graphs load, match capture's parts, and bad specs fail clearly."""

import json

import pytest

import register
from capture import PART_IDS, PARTS, EigenbodyError


def test_human_matches_capture_parts():
    m = register.HUMAN
    assert m.part_names == PARTS
    assert m.label_ids == PART_IDS
    assert m.root.name == "trunk"
    assert set(m.mirror_pairs()) == {("left_arm", "right_arm"), ("left_leg", "right_leg")}
    assert {j.name for j in m.joints} == set(__import__("capture").JOINTS)
    assert register.default_body_model() is register.default_body_model()


def test_quadruped_ships_and_loads_by_name():
    q = register.load_body_model("quadruped")
    assert q.root.name == "body" and len(q.parts) == 7
    assert ("front_left_leg", "front_right_leg") in q.mirror_pairs()
    assert q.part_order()[0] == "body"


def _spec():
    return json.loads(register.builtin_model_path("human").read_text())


def test_toml_and_json_give_the_same_model(tmp_path):
    d = _spec()
    lines = [f'name = "{d["name"]}"']
    for p in d["parts"]:
        lines.append("[[parts]]")
        for k in ("name", "proximal_junction", "mirror", "side"):
            if p.get(k) is not None:
                lines.append(f'{k} = "{p[k]}"')
        lines.append(f"label_id = {p['label_id']}")
        if p.get("distal_junction"):
            lines.append(f'distal_junction = "{p["distal_junction"]}"')
        for k in ("length", "thickness", "volume"):
            if p.get(k):
                lines.append(f"{k} = {{ median_ratio = {p[k]['median_ratio']}, sigma = {p[k]['sigma']} }}")
        for k in ("rise", "align"):
            if p.get(k):
                lines.append(f"{k} = {{ mean = {p[k]['mean']}, sigma = {p[k]['sigma']} }}")
        if p.get("junction_keep_behind_radii") is not None:
            lines.append(f"junction_keep_behind_radii = {p['junction_keep_behind_radii']}")
        if p.get("proximal_fill_ratio") is not None:
            lines.append(f"proximal_fill_ratio = {p['proximal_fill_ratio']}")
    path = tmp_path / "h.toml"
    path.write_text("\n".join(lines) + "\n")
    m = register.load_body_model(path)
    assert m.part_names == register.HUMAN.part_names
    assert m.parts == register.HUMAN.parts


@pytest.mark.parametrize(
    "edit, words",
    [
        (lambda d: d["parts"][2].update(mirror="nobody"), "mirror"),
        (lambda d: d["parts"][1].update(proximal_junction="nowhere"), "junction"),
        (lambda d: d["parts"][1].update(label_id=1), "label ids"),
        (lambda d: d["parts"][1]["length"].update(sigma=0), "sigma"),
        (lambda d: d["parts"][1].pop("length"), "length"),
        (lambda d: d["joints"][0].update(kind="wobble"), "kind"),
    ],
)
def test_bad_specs_name_the_file_and_the_problem(tmp_path, edit, words):
    d = _spec()
    edit(d)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(d))
    with pytest.raises(EigenbodyError, match=words) as e:
        register.load_body_model(path)
    assert "bad.json" in str(e.value) or "human" in str(e.value)


def test_missing_and_corrupt_files(tmp_path):
    with pytest.raises(EigenbodyError, match="not found"):
        register.load_body_model(tmp_path / "none.json")
    p = tmp_path / "x.json"
    p.write_text("{not json")
    with pytest.raises(EigenbodyError, match="x.json"):
        register.load_body_model(p)
    with pytest.raises(EigenbodyError, match="not shipped"):
        register.builtin_model_path("octopus")


def test_params_validate():
    with pytest.raises(EigenbodyError, match="contact_floor"):
        register.RegisterParams(contact_floor=2.0)
    with pytest.raises(EigenbodyError, match="max_merge_pieces"):
        register.RegisterParams(max_merge_pieces=0)
