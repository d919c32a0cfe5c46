import numpy as np
import pytest

pytestmark = pytest.mark.realdata


def test_uu_imports_frame_200_and_carves(dataset, import_and_carve):
    src = dataset("uu-4cam-seated")
    cap, res, iou = import_and_carve(src, 0.02, ["--frames", "200", "--no-images"])
    assert cap.frame_ids == ("000200",)
    assert cap.metadata["silhouette_params"]["method"] == "mog2"
    assert cap.metadata["calibration"]["scale_to_m"] == pytest.approx(0.001)
    assert min(iou.values()) >= 0.85, iou
    # -z up and millimetres converted: cameras 1.6-2.2 m above the floor, subject about 1.8 m
    centres = np.array([c.center_world for c in cap.rig])
    assert np.all((centres[:, 2] > 1.4) & (centres[:, 2] < 2.4)), centres
    pts = res.grid.occupied_centers()
    assert 1.5 < pts[:, 2].max() < 2.1 and pts[:, 2].min() < 0.2, (pts.min(0), pts.max(0))
    assert 30_000 < res.grid.count < 120_000  # the data README: about 60k at 20 mm
