"""Image/video folders with a calibration -> capture folders; bad input through the CLI.

A sphere of known radius is "photographed" by a ring of cameras (each pixel's ray
is intersected with the sphere), so every import can be checked by carving it.
"""

import json

import cv2
import numpy as np
import pytest

import carve
from capture import (
    Camera,
    EigenbodyError,
    Rig,
    open_image_folder,
    parse_frames,
    read_capture,
    write_capture,
)
from capture.formats import (
    write_camera_xml,
    write_colmap,
    write_easymocap,
    write_projection_matrices,
)
from eigenbody.cli import main

W, H = 160, 120
CENTRE, RADIUS = np.array([0.0, 0.0, 1.0]), 0.3


def ring(n=6):
    cams = []
    for i in range(n):
        a = 2 * np.pi * i / n
        c = np.array([2.5 * np.cos(a), 2.5 * np.sin(a), 1.6])
        z = CENTRE - c
        z /= np.linalg.norm(z)
        x = np.cross(z, [0, 0, 1.0])
        x /= np.linalg.norm(x)
        R = np.stack([x, np.cross(z, x), z])
        cams.append(Camera(f"cam{i + 1}", [[150, 0, 80], [0, 150, 60], [0, 0, 1]], [], W, H, R, -R @ c))
    return Rig(tuple(cams))


def sphere_mask(cam):
    v, u = np.mgrid[:H, :W]
    o, d = cam.backproject(np.stack([u.ravel(), v.ravel()], 1).astype(float))
    oc = o - CENTRE
    b = (d * oc).sum(1)
    disc = b * b - ((oc * oc).sum(1) - RADIUS**2)
    return (disc >= 0).reshape(H, W)


def photo(cam, rng, bg=None, colour=(220, 220, 220)):
    img = np.full((H, W, 3), 20.0) if bg is None else bg.astype(float).copy()
    img[sphere_mask(cam)] = colour
    return np.clip(img + rng.normal(0, 2, img.shape), 0, 255).astype(np.uint8)


def backdrop(rng):
    v, u = np.mgrid[:H, :W]
    b = np.stack([100 + 30 * np.sin(u / 13.0), 150 + 20 * np.cos(v / 9.0), 90 + 0 * u], 2)
    return np.clip(b, 0, 255).astype(np.uint8)


def check_carves(cap, min_iou=0.85):
    frame = cap.frame(0)
    res = carve.carve_frame(cap.rig, frame.silhouettes, carve.CarveParams(voxel_size_m=0.03))
    assert res.grid.count > 0, res.message
    assert min(res.reprojection_iou.values()) >= min_iou, res.reprojection_iou
    centre = res.grid.occupied_centers().mean(axis=0)
    np.testing.assert_allclose(centre, CENTRE, atol=0.03)
    return res


# ------------------------------------------------------------------ layouts
@pytest.fixture
def pa_folder(tmp_path):
    """Flat folder: cam1.pa + cam1.png ... (like eth-david-18)."""
    rng = np.random.default_rng(0)
    rig = ring()
    d = tmp_path / "pa"
    write_projection_matrices(d, rig)
    for cam in rig:
        cv2.imwrite(str(d / f"{cam.name}.png"), photo(cam, rng))
    return d


def test_flat_projection_folder_thresholded(pa_folder, tmp_path):
    cap = open_image_folder(pa_folder, silhouette={"method": "threshold", "threshold": 0.45},
                            calibration_options={"up": "+z"})
    assert cap.rig.names == [f"cam{i}" for i in range(1, 7)]
    assert cap.frame_ids == ("000000",)
    for cam in cap.rig:
        m = cap.frame(0).silhouettes[cam.name]
        assert (m ^ sphere_mask(cam)).sum() <= 0.03 * sphere_mask(cam).sum()
    check_carves(cap)
    out = write_capture(tmp_path / "cap", cap)
    back = read_capture(out)
    assert back.metadata["calibration"]["format"] == "projection"
    assert back.metadata["silhouette_params"]["method"] == "threshold"
    assert set(back.frame(0).images) == set(cap.rig.names)


def test_cli_import_and_input_untouched(pa_folder, tmp_path, capsys):
    before = sorted((p.name, p.stat().st_mtime_ns) for p in pa_folder.iterdir())
    rc = main(["import", str(pa_folder), "--out", str(tmp_path / "cap"), "--up", "+z",
               "--silhouette-method", "threshold", "--no-progress"])
    assert rc == 0, capsys.readouterr().err
    assert "6 cameras (projection" in capsys.readouterr().out
    assert sorted((p.name, p.stat().st_mtime_ns) for p in pa_folder.iterdir()) == before
    cap = read_capture(tmp_path / "cap")
    check_carves(cap)
    sheet = cv2.imread(str(tmp_path / "cap-preview.png"))  # contact sheet: 4 + 2 tiles of 320 px
    assert sheet is not None and sheet.shape[1] == 4 * 320 and sheet.shape[0] == 2 * 240
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def _write_video(path, frames):
    vw = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 25, (W, H))
    assert vw.isOpened(), "OpenCV cannot write MJPG .avi here"
    for f in frames:
        vw.write(f)
    vw.release()


@pytest.fixture
def video_folder(tmp_path):
    """cam1/config.xml + cam1/video.avi + cam1/background.avi ... (like uu-4cam-seated)."""
    rng = np.random.default_rng(0)
    rig = ring(4)
    d = tmp_path / "vid"
    A = np.diag([1.0, -1.0, -1.0])  # the files' world has -z up and millimetres
    file_rig = Rig(tuple(Camera(c.name, c.K, c.dist, c.width, c.height, c.R @ A, 1000 * c.t) for c in rig))
    write_camera_xml(d, file_rig)
    bg = backdrop(rng)
    for cam in rig:
        plate = [np.clip(bg + rng.normal(0, 2, bg.shape), 0, 255).astype(np.uint8) for _ in range(10)]
        _write_video(d / cam.name / "background.avi", plate)
        _write_video(d / cam.name / "video.avi", [photo(cam, rng, bg, (200, 40, 200)) for _ in range(6)])
    return d


@pytest.mark.parametrize("method", ["plate", "mog2", "knn"])
def test_video_folder_with_plate(video_folder, method):
    cap = open_image_folder(video_folder, silhouette=method, frames="1:6:2")
    assert cap.frame_ids == ("000001", "000003", "000005")
    assert cap.metadata["calibration"]["scale_to_m"] == pytest.approx(0.001)
    assert cap.metadata["source_frames"]["count"] == 6
    for cam in cap.rig:
        assert cam.center_world[2] > 1.0  # -z up converted to +z up
    check_carves(cap)


def test_easymocap_with_given_masks(tmp_path):
    rng = np.random.default_rng(0)
    rig = ring(5)
    d = tmp_path / "mocap"
    write_easymocap(d, rig)
    for cam in rig:
        (d / "images" / cam.name).mkdir(parents=True)
        (d / "silhouettes" / cam.name).mkdir(parents=True)
        for k in range(2):
            cv2.imwrite(str(d / "images" / cam.name / f"{k:06d}.jpg"), photo(cam, rng))
            m = sphere_mask(cam).astype(np.uint8)  # 0/1 masks
            cv2.imwrite(str(d / "silhouettes" / cam.name / f"{k:06d}.png"), m)
    cap = open_image_folder(d)
    assert cap.metadata["silhouette_params"]["method"] == "mask"
    assert len(cap) == 2
    for cam in rig:
        np.testing.assert_array_equal(cap.frame(1).silhouettes[cam.name], sphere_mask(cam))
    check_carves(cap)


def test_colmap_named_images(tmp_path):
    rng = np.random.default_rng(0)
    rig = ring(6)
    d = tmp_path / "proj"
    write_colmap(d / "sparse" / "0", rig)
    (d / "images").mkdir()
    for cam in rig:
        cv2.imwrite(str(d / "images" / f"{cam.name}.png"), photo(cam, rng))
    cv2.imwrite(str(d / "images" / "cam9.png"), photo(rig[0], rng))  # not registered by COLMAP
    cap = open_image_folder(d, silhouette="threshold", calibration_options={"up": "+z"})
    assert cap.metadata["calibration"]["format"] == "colmap"
    assert [p.endswith("cam9.png") for p in cap.metadata["images_not_in_calibration"]] == [True]
    check_carves(cap)


def test_parse_frames():
    assert parse_frames(None, 4) == [0, 1, 2, 3]
    assert parse_frames("all", 3) == [0, 1, 2]
    assert parse_frames("::10", 25) == [0, 10, 20]
    assert parse_frames("2,0,2", 3) == [0, 2]
    with pytest.raises(EigenbodyError, match="out of range"):
        parse_frames("7", 3)
    with pytest.raises(EigenbodyError, match="expected 'all'"):
        parse_frames("two", 3)


# ------------------------------------------------------------------ bad input
def cli_error(args, capsys):
    """Run the CLI; it must exit 2 with exactly one line on stderr and no traceback."""
    rc = main(args)
    err = capsys.readouterr().err
    assert rc == 2, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def test_corrupt_image(pa_folder, tmp_path, capsys):
    (pa_folder / "cam3.png").write_bytes(b"\x89PNG\r\n\x1a\n this is not a png")
    with pytest.raises(EigenbodyError, match=r"cam3\.png: cannot decode image"):
        open_image_folder(pa_folder, silhouette="threshold").frame(0)
    line = cli_error(["import", str(pa_folder), "--out", str(tmp_path / "o"),
                      "--silhouette-method", "threshold", "--no-progress"], capsys)
    assert "cam3.png" in line and "cannot decode" in line
    assert not (tmp_path / "o").exists()


def test_calibration_with_a_camera_missing(pa_folder, tmp_path, capsys):
    (pa_folder / "cam4.pa").unlink()
    with pytest.raises(EigenbodyError, match=r"no camera in the calibration for .*cam4\.png"):
        open_image_folder(pa_folder, silhouette="threshold")
    line = cli_error(["import", str(pa_folder), "--out", str(tmp_path / "o"), "--no-progress",
                      "--silhouette-method", "threshold"], capsys)
    assert "cam4.png" in line


def test_camera_folder_without_calibration(video_folder, tmp_path, capsys):
    (video_folder / "cam2" / "config.xml").unlink()
    line = cli_error(["import", str(video_folder), "--out", str(tmp_path / "o"), "--no-progress",
                      "--silhouette-method", "plate"], capsys)
    assert "cam2" in line and "no calibration" in line


def test_mask_of_the_wrong_size(tmp_path, capsys):
    rig = ring(3)
    d = tmp_path / "m"
    write_easymocap(d, rig)
    for cam in rig:
        (d / "silhouettes" / cam.name).mkdir(parents=True)
        cv2.imwrite(str(d / "silhouettes" / cam.name / "000000.png"),
                    sphere_mask(cam).astype(np.uint8) * 255)
    bad = d / "silhouettes" / "cam2" / "000000.png"
    cv2.imwrite(str(bad), np.zeros((60, 80), np.uint8))
    with pytest.raises(EigenbodyError, match=r"cam2/000000\.png: mask is 80x60, expected"):
        open_image_folder(d).frame(0)
    line = cli_error(["import", str(d), "--out", str(tmp_path / "o"), "--no-progress"], capsys)
    assert str(bad) in line and "80x60" in line


def test_unreadable_video(video_folder, tmp_path, capsys):
    bad = video_folder / "cam3" / "video.avi"
    bad.write_bytes(b"RIFF\x00\x00\x00\x00AVI garbage" * 10)
    with pytest.raises(EigenbodyError, match=r"cam3/video\.avi"):
        open_image_folder(video_folder, silhouette="plate")
    line = cli_error(["import", str(video_folder), "--out", str(tmp_path / "o"), "--no-progress",
                      "--silhouette-method", "plate"], capsys)
    assert str(bad) in line


def test_unknown_calibration_format(pa_folder, tmp_path, capsys):
    for p in pa_folder.glob("*.pa"):
        p.unlink()
    calib = pa_folder / "calib.json"
    calib.write_text(json.dumps({"cameras": []}))
    line = cli_error(["import", str(pa_folder), "--out", str(tmp_path / "o"), "--no-progress"], capsys)
    assert str(pa_folder) in line and "no known calibration" in line
    line = cli_error(["import", str(pa_folder), "--out", str(tmp_path / "o"), "--no-progress",
                      "--calibration", str(calib)], capsys)
    assert "calib.json: unknown calibration format" in line


def test_cli_error_from_a_real_process(pa_folder, tmp_path):
    """The installed entry point: one line on stderr, exit status 2, no traceback."""
    import subprocess
    import sys

    (pa_folder / "cam2.png").write_bytes(b"not an image")
    proc = subprocess.run(
        [sys.executable, "-m", "eigenbody", "import", str(pa_folder), "--out", str(tmp_path / "o"),
         "--silhouette-method", "threshold", "--no-progress"],
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "cam2.png" in lines[0] and "Traceback" not in proc.stderr


def test_thu_layout_with_a_camera_missing_from_the_calibration(tmp_path, capsys):
    """A THU-style folder (recipe detected): 4 images and masks, 3 calibrated cameras."""
    from capture.formats import write_thu_calib

    rng = np.random.default_rng(0)
    rig = ring(4)
    d = tmp_path / "thu"
    (d / "images").mkdir(parents=True)
    (d / "silhouettes").mkdir()
    for i, cam in enumerate(rig):
        cv2.imwrite(str(d / "images" / f"lkB_{i + 1:05d}.png"), photo(cam, rng))
        cv2.imwrite(str(d / "silhouettes" / f"lkB_000{i}_segmented.png"),
                    np.repeat(sphere_mask(cam)[..., None], 3, 2).astype(np.uint8) * 255)
    write_thu_calib(d / "CalibParamsB.txt", Rig(rig.cameras[:3]))
    line = cli_error(["import", str(d), "--out", str(tmp_path / "o"), "--no-progress",
                      "--units", "m", "--up", "+z"], capsys)
    assert "CalibParamsB.txt" in line and "lkB_00004.png" in line and "missing" in line
    write_thu_calib(d / "CalibParamsB.txt", rig)  # complete: imports and carves
    cap = open_image_folder(d, calibration_options={"units": "m", "up": "+z"})
    assert cap.metadata["provenance"]["recipe"] == "thu-20cam-dress"
    check_carves(cap)


def test_masks_not_matching_the_frames(tmp_path):
    rng = np.random.default_rng(0)
    rig = ring(3)
    d = tmp_path / "m"
    write_easymocap(d, rig)
    for cam in rig:
        (d / "images" / cam.name).mkdir(parents=True)
        (d / "silhouettes" / cam.name).mkdir(parents=True)
        for k in range(3):
            cv2.imwrite(str(d / "images" / cam.name / f"{k:06d}.png"), photo(cam, rng))
        for k in range(2 if cam.name == "cam2" else 3):
            cv2.imwrite(str(d / "silhouettes" / cam.name / f"{k:06d}.png"),
                        sphere_mask(cam).astype(np.uint8) * 255)
    with pytest.raises(EigenbodyError, match="'cam2' has 3 frames of pictures .* but 2 masks"):
        open_image_folder(d)


def test_frame_ids_from_shared_file_names(tmp_path):
    rng = np.random.default_rng(0)
    rig = ring(3)
    d = tmp_path / "named"
    write_easymocap(d, rig)
    for cam in rig:
        (d / "images" / cam.name).mkdir(parents=True)
        for k in (10, 20, 30):
            cv2.imwrite(str(d / "images" / cam.name / f"{k:06d}.png"), photo(cam, rng))
    cap = open_image_folder(d, silhouette="threshold", frames="1:")
    assert cap.frame_ids == ("000020", "000030")
    assert cap.frame("000030").frame_id == "000030"
    check_carves(cap)
