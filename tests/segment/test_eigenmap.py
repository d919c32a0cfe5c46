"""The Laplacian eigenmap: residuals, orthonormality, null space, solvers, fallback, signs."""

import numpy as np
import pytest
import scipy.sparse as sp

from capture import EigenbodyError
from segment import SegmentParams, build_graph, eigen_residuals, laplacian, laplacian_eigenmap


def _rod_graph(shape=(30, 4, 4)):
    return build_graph(np.argwhere(np.ones(shape, bool)).astype(np.int64), 26)


def _dense_reference(W, d):
    lam, V = np.linalg.eigh(laplacian(W).toarray())
    return lam[1 : d + 1]


@pytest.mark.parametrize("solver", ["dense", "arpack", "lobpcg"])
def test_residuals_and_orthonormality(solver):
    W = _rod_graph()
    p = SegmentParams(solver=solver)
    Y, lam, info = laplacian_eigenmap(W, 6, p)
    assert info["solver"] == solver and info["converged"]
    assert Y.shape == (W.shape[0], 6)
    np.testing.assert_allclose(Y.T @ Y, np.eye(6), atol=1e-10)
    res = eigen_residuals(laplacian(W), Y, lam)
    assert np.all(res <= p.residual_tol * lam[-1])
    np.testing.assert_allclose(lam, _dense_reference(W, 6), rtol=1e-4)
    # orthogonal to the constant vector: the null vector is skipped
    assert np.abs(Y.sum(axis=0)).max() < 1e-8 * np.sqrt(W.shape[0])


def test_null_space_skipped_per_component():
    idx = np.argwhere(np.ones((20, 3, 3), bool)).astype(np.int64)
    W = build_graph(np.r_[idx, idx + [0, 10, 0]], 26)  # two separate rods
    Y, lam, info = laplacian_eigenmap(W, 3, SegmentParams(solver="arpack"))
    assert info["n_components"] == 2
    assert np.all(lam > 1e-6)
    ref = np.linalg.eigvalsh(laplacian(W).toarray())[2:5]
    np.testing.assert_allclose(lam, ref, rtol=1e-6)
    # each column is orthogonal to both component indicators
    half = idx.shape[0]
    assert np.abs(Y[:half].sum(axis=0)).max() < 1e-8
    assert np.abs(Y[half:].sum(axis=0)).max() < 1e-8


def test_solver_chosen_by_size():
    small = _rod_graph((10, 4, 4))
    mid = _rod_graph((40, 4, 4))
    p = SegmentParams(dense_max_nodes=200, arpack_max_nodes=500)
    assert laplacian_eigenmap(small, 4, p)[2]["solver"] == "dense"
    assert laplacian_eigenmap(mid, 4, p)[2]["solver"] == "lobpcg"
    p = SegmentParams(dense_max_nodes=200, arpack_max_nodes=5000)
    assert laplacian_eigenmap(mid, 4, p)[2]["solver"] == "arpack"


def test_fallback_when_lobpcg_does_not_converge():
    W = _rod_graph((40, 4, 4))
    p = SegmentParams(solver="lobpcg", lobpcg_maxiter=1, coarse_start=False)
    Y, lam, info = laplacian_eigenmap(W, 6, p)
    assert info["tried"][0]["solver"] == "lobpcg" and not info["tried"][0]["ok"]
    assert info["solver"] == "arpack" and info["converged"]
    np.testing.assert_allclose(lam, _dense_reference(W, 6), rtol=1e-6)


def test_signs_are_deterministic():
    W = _rod_graph()
    a = laplacian_eigenmap(W, 4, SegmentParams(solver="arpack", seed=1))[0]
    b = laplacian_eigenmap(W, 4, SegmentParams(solver="lobpcg", seed=7))[0]
    # same vectors up to solver accuracy, same signs
    assert np.all(np.sum(a * b, axis=0) > 0.999)


def test_bad_requests():
    W = _rod_graph((3, 2, 1))
    with pytest.raises(EigenbodyError, match="non-zero eigenvalues"):
        laplacian_eigenmap(W, 10)
    with pytest.raises(EigenbodyError, match="sparse"):
        laplacian_eigenmap(np.eye(3), 1)
    with pytest.raises(EigenbodyError, match="solver"):
        SegmentParams(solver="magic")
    assert sp.issparse(W)


def test_lobpcg_eigenmap_is_reproducible():
    # pyamg's spectral-radius estimate draws from numpy's global RNG; the preconditioner is built with it
    # seeded from params.seed, so two calls give the same vectors (they differed by up to 2.5e-4 before)
    W = _rod_graph((60, 6, 6))
    p = SegmentParams(solver="lobpcg", coarse_min_nodes=10**9)
    np.random.seed(1)  # noqa: NPY002 (the legacy global RNG is what pyamg draws from)
    Y1, lam1, _ = laplacian_eigenmap(W, 6, p)
    np.random.seed(2)  # noqa: NPY002 (the legacy global RNG is what pyamg draws from)
    Y2, lam2, _ = laplacian_eigenmap(W, 6, p)
    np.testing.assert_array_equal(Y1, Y2)
    np.testing.assert_array_equal(lam1, lam2)
    # and the caller's global RNG state is left as it was
    np.random.seed(3)  # noqa: NPY002 (the legacy global RNG is what pyamg draws from)
    before = np.random.rand()  # noqa: NPY002
    np.random.seed(3)  # noqa: NPY002 (the legacy global RNG is what pyamg draws from)
    laplacian_eigenmap(W, 6, p)
    assert np.random.rand() == before  # noqa: NPY002
