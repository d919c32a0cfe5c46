"""The fixed-lam smoothing spline used by spline growing against scipy's make_smoothing_spline."""

import numpy as np
import pytest
from scipy.interpolate import make_smoothing_spline

from segment._spline import _smoothing_spline


@pytest.mark.parametrize("seed", range(20))
def test_smoothing_spline_matches_scipy(seed):
    rng = np.random.default_rng(seed)
    m = int(rng.integers(5, 60))
    x = np.sort(rng.uniform(-3, 3, m))
    x = x[np.concatenate([[True], np.diff(x) > 1e-6])]
    y = rng.normal(size=(x.size, 3)) if seed % 2 else rng.normal(size=x.size)
    w = rng.uniform(0.5, 20.0, x.size)
    lam = float(10 ** rng.uniform(-6, 1))
    ref = make_smoothing_spline(x, y, w=w, lam=lam)
    ours = _smoothing_spline(x, y, w, lam)
    np.testing.assert_allclose(ours.c, ref.c, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(ours.t, ref.t)
    xs = np.linspace(x[0], x[-1], 50)
    np.testing.assert_allclose(ours(xs), ref(xs), rtol=1e-10, atol=1e-12)


def test_smoothing_spline_rejects_nan_like_scipy():
    x = np.linspace(0, 1, 10)
    y = np.sin(x)
    y[3] = np.nan
    with pytest.raises(ValueError):
        make_smoothing_spline(x, y, lam=1e-3)
    with pytest.raises(ValueError):
        _smoothing_spline(x, y, np.ones_like(x), 1e-3)
