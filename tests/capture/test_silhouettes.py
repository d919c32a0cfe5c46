"""Silhouette extraction on synthetic images built here (truth by construction)."""

import numpy as np
import pytest

from capture import (
    EigenbodyError,
    SilhouetteParams,
    clean_mask,
    extract_silhouettes,
    mask_from_image,
    median_background,
)

H, W = 120, 160


def iou(a, b):
    return (a & b).sum() / (a | b).sum()


def ellipse(cy=60, cx=80, ry=35, rx=20):
    v, u = np.mgrid[:H, :W]
    return ((v - cy) / ry) ** 2 + ((u - cx) / rx) ** 2 <= 1


def textured_background(rng):
    """A coloured, smoothly varying background with sensor noise (uint8 BGR)."""
    v, u = np.mgrid[:H, :W]
    base = np.stack([90 + 40 * np.sin(u / 17.0), 140 + 30 * np.cos(v / 11.0),
                     60 + 20 * np.sin((u + v) / 23.0)], axis=2)
    return np.clip(base + rng.normal(0, 2, base.shape), 0, 255).astype(np.uint8)


def scene(rng, with_shadow=True, subject_bgr=(40, 60, 220)):
    """Background + subject ellipse (+ a cast shadow beside it); returns image, truth, shadow."""
    bg = textured_background(rng)
    img = np.clip(bg.astype(float) + rng.normal(0, 2, bg.shape), 0, 255)
    shadow = np.zeros((H, W), bool)
    if with_shadow:
        shadow = ellipse(95, 115, 12, 30) & ~ellipse()
        img[shadow] *= 0.6  # darker, same hue and saturation
    truth = ellipse()
    img[truth] = subject_bgr
    img = np.clip(img + rng.normal(0, 2, img.shape), 0, 255).astype(np.uint8)
    return img, truth, shadow, bg


def plates(rng, n=20):
    bg = textured_background(rng)
    return [np.clip(bg + rng.normal(0, 2, bg.shape), 0, 255).astype(np.uint8) for _ in range(n)]


@pytest.mark.parametrize("space", ["hsv", "lab"])
def test_plate_difference_suppresses_shadows(space):
    rng = np.random.default_rng(0)
    img, truth, shadow, bg = scene(rng)
    p = SilhouetteParams(method="plate", colour_space=space)
    m = extract_silhouettes([img], p, background=bg)[0]
    assert m.dtype == bool and m.shape == (H, W)
    assert iou(m, truth) > 0.95
    assert (m & shadow).sum() < 0.05 * shadow.sum()
    # without suppression the shadow is foreground: the option does something
    loose = SilhouetteParams(method="plate", colour_space=space, shadow_suppression=False,
                             keep_largest=False)
    m2 = extract_silhouettes([img], loose, background=bg)[0]
    assert (m2 & shadow).sum() > 0.5 * shadow.sum()


def test_plate_background_from_plate_frames_and_from_the_sequence():
    rng = np.random.default_rng(0)
    bg = textured_background(rng)
    frames, truths = [], []
    for k in range(15):  # the subject moves across the sequence
        img = np.clip(bg + rng.normal(0, 2, bg.shape), 0, 255).astype(np.uint8)
        t = ellipse(60, 25 + 8 * k, 20, 12)
        img[t] = (200, 40, 200)  # magenta, far from the greenish background
        frames.append(img)
        truths.append(t)
    med = median_background(frames)
    assert np.abs(med.astype(int) - bg.astype(int)).max() < 12
    p = SilhouetteParams(method="plate")
    from_seq = extract_silhouettes(frames, p)
    from_plate = extract_silhouettes(frames, p, training=plates(rng))
    for a, b, t in zip(from_seq, from_plate, truths, strict=True):
        assert iou(a, t) > 0.9 and iou(b, t) > 0.9


@pytest.mark.parametrize("method", ["mog2", "knn"])
def test_opencv_subtractors_trained_on_a_plate(method):
    rng = np.random.default_rng(0)
    img, truth, _, _ = scene(rng, with_shadow=False)
    m = extract_silhouettes([img], SilhouetteParams(method=method), training=plates(rng, 30))[0]
    assert iou(m, truth) > 0.9


def test_threshold_on_a_dark_background():
    rng = np.random.default_rng(0)
    img = rng.integers(0, 30, (H, W, 3)).astype(np.uint8)
    truth = ellipse()
    img[truth] = 200
    img[5:8, 5:8] = 250  # a bright speck away from the subject
    m = extract_silhouettes([img], SilhouetteParams(method="threshold", threshold=0.45))[0]
    np.testing.assert_array_equal(m, truth)  # the speck is not the largest component
    grey = img[..., 0]
    m2 = extract_silhouettes([grey], SilhouetteParams(method="threshold", threshold_on="max"))[0]
    np.testing.assert_array_equal(m2, truth)


@pytest.mark.parametrize("scale", [255, 1])
@pytest.mark.parametrize("rgb", [False, True])
def test_given_masks_0_255_or_0_1_grey_or_rgb(scale, rgb):
    truth = ellipse()
    m = truth.astype(np.uint8) * scale
    if rgb:
        m = np.repeat(m[..., None], 3, axis=2)
    out = extract_silhouettes([m], SilhouetteParams(method="mask"))[0]
    np.testing.assert_array_equal(out, truth)
    np.testing.assert_array_equal(mask_from_image(m), truth)


def test_mask_threshold_splits_grey_levels():
    m = np.zeros((H, W), np.uint8)
    m[:, :50] = 100
    m[:, 100:] = 200
    p = SilhouetteParams(method="mask", mask_threshold=0.5, keep_largest=False, open_px=0,
                         close_px=0)
    out = extract_silhouettes([m], p)[0]
    assert not out[:, :50].any() and out[:, 100:].all()


def test_clean_mask_keeps_largest_fills_holes_and_dilates_erodes():
    truth = ellipse()
    m = truth.copy()
    m[60, 80] = False  # a hole
    m[3:5, 3:5] = True  # a speck
    out = clean_mask(m, SilhouetteParams(open_px=0, close_px=0, fill_holes=True))
    np.testing.assert_array_equal(out, truth)
    kept = clean_mask(m, SilhouetteParams(open_px=0, close_px=0, keep_largest=False,
                                          min_component_px=10))
    assert not kept[3:5, 3:5].any() and not kept[60, 80]
    grown = clean_mask(truth, SilhouetteParams(open_px=0, close_px=0, dilate_px=10, erode_px=7))
    assert grown.sum() > truth.sum() and (grown | truth).sum() == grown.sum()


def test_bad_inputs():
    with pytest.raises(EigenbodyError, match="silhouette method"):
        SilhouetteParams(method="magic")
    with pytest.raises(EigenbodyError, match="threshold must be in"):
        SilhouetteParams(threshold=2.0)
    with pytest.raises(EigenbodyError, match=r"cam7 \[1\].*expected 160x120"):
        extract_silhouettes([np.zeros((H, W), np.uint8), np.zeros((10, 10), np.uint8)],
                            SilhouetteParams(method="threshold"), where="cam7")
    with pytest.raises(EigenbodyError, match="background is 10x10"):
        extract_silhouettes([np.zeros((H, W, 3), np.uint8)], SilhouetteParams(method="plate"),
                            background=np.zeros((10, 10, 3), np.uint8))
    with pytest.raises(EigenbodyError, match="unknown silhouette parameter"):
        SilhouetteParams.from_dict({"method": "plate", "colour": "red"})


def test_params_round_trip_through_dict():
    p = SilhouetteParams(method="knn", shadow_value_ratio=(0.3, 0.9), dilate_px=3)
    assert SilhouetteParams.from_dict(p.to_dict()) == p
