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


def _arpack_reference(W, d, c=1):
    """The d smallest non-zero eigenvalues of L by ARPACK shift-invert to machine precision (c null vectors)."""
    import scipy.sparse.linalg as sla

    vals = sla.eigsh(laplacian(W).tocsc(), k=d + c, sigma=-1e-3, which="LM", tol=0,
                     v0=np.random.default_rng(0).standard_normal(W.shape[0]))[0]
    return np.sort(vals)[c:]


def _cross_graph():
    """A 3-D cross: four arms (25 x 3 x 3) from a 5 x 5 x 5 core; its eigenvalues come in exactly degenerate pairs."""
    occ = np.zeros((55, 55, 5), bool)
    occ[25:30, 25:30, :] = True
    occ[:, 26:29, 1:4] = True
    occ[26:29, :, 1:4] = True
    return build_graph(np.argwhere(occ).astype(np.int64), 26)


@pytest.mark.parametrize("graph", ["rod", "cross"])
def test_own_lobpcg_reaches_a_tight_residual(graph):
    # below own_lobpcg_below_tol the solve is our own block iteration (stops when the d wanted pairs converge);
    # it must meet the requested residual and agree with the dense solution, degenerate pairs included
    W = _rod_graph((60, 6, 6)) if graph == "rod" else _cross_graph()
    p = SegmentParams(solver="lobpcg", residual_tol=1e-8, coarse_min_nodes=1000, lobpcg_maxiter=500)
    Y, lam, info = laplacian_eigenmap(W, 6, p)
    assert info["solver"] == "lobpcg" and info["lobpcg"] == "own" and info["converged"]
    assert info["tried"] == [{"solver": "lobpcg", "max_residual": info["residuals"].max(),
                              "iterations": info["iterations"], "ok": True}]  # no fallback was needed
    L = laplacian(W)
    assert np.all(eigen_residuals(L, Y, lam) <= 1e-8 * lam[-1])
    np.testing.assert_allclose(Y.T @ Y, np.eye(6), atol=1e-10)
    assert np.abs(Y.sum(axis=0)).max() < 1e-8 * np.sqrt(W.shape[0])
    np.testing.assert_allclose(lam, _arpack_reference(W, 6), rtol=1e-10)


def test_own_and_scipy_lobpcg_find_the_same_subspace():
    W = _rod_graph((60, 6, 6))
    Ys = {}
    for below in (0.0, np.inf):  # 0: scipy's lobpcg at every tolerance; inf: ours at every tolerance
        p = SegmentParams(solver="lobpcg", residual_tol=1e-7, coarse_min_nodes=1000, own_lobpcg_below_tol=below)
        Y, lam, info = laplacian_eigenmap(W, 6, p)
        assert info["lobpcg"] == ("scipy" if below == 0 else "own") and info["converged"]
        Ys[below] = Y
    # the same invariant subspace: the singular values of Y_a^T Y_b are cosines of its principal angles
    cos = np.linalg.svd(Ys[0.0].T @ Ys[np.inf], compute_uv=False)
    assert cos.min() > 1 - 1e-9


def test_own_lobpcg_stops_on_the_wanted_pairs_only():
    # scipy's lobpcg waits for the extra_vectors as well; ours stops when the d wanted pairs are there, so it
    # makes fewer iterations to the same tolerance (counts, not times: no timed assertion)
    W = _rod_graph((60, 6, 6))
    its = {}
    for below in (0.0, np.inf):
        p = SegmentParams(solver="lobpcg", residual_tol=1e-7, coarse_min_nodes=1000, own_lobpcg_below_tol=below)
        its[below] = laplacian_eigenmap(W, 6, p)[2]["iterations"]
    assert its[np.inf] < its[0.0]


def test_own_lobpcg_is_reproducible_and_falls_back():
    W = _cross_graph()
    p = SegmentParams(solver="lobpcg", residual_tol=1e-6, coarse_min_nodes=1000)
    np.random.seed(1)  # noqa: NPY002 (the legacy global RNG, which pyamg draws from)
    Y1, lam1, _ = laplacian_eigenmap(W, 6, p)
    np.random.seed(2)  # noqa: NPY002
    Y2, lam2, _ = laplacian_eigenmap(W, 6, p)
    np.testing.assert_array_equal(Y1, Y2)
    np.testing.assert_array_equal(lam1, lam2)
    # one iteration cannot reach 1e-6: the result is rejected and ARPACK's used
    p = SegmentParams(solver="lobpcg", residual_tol=1e-6, coarse_min_nodes=1000, lobpcg_maxiter=1)
    Y, lam, info = laplacian_eigenmap(W, 6, p)
    assert info["tried"][0]["solver"] == "lobpcg" and not info["tried"][0]["ok"]
    assert info["tried"][0]["iterations"] == 1
    assert info["solver"] == "arpack" and info["converged"]


def test_own_lobpcg_skips_the_null_space_of_each_component():
    idx = np.argwhere(np.ones((40, 5, 5), bool)).astype(np.int64)
    W = build_graph(np.r_[idx, idx + [0, 10, 0]], 26)  # two separate rods
    p = SegmentParams(solver="lobpcg", residual_tol=1e-8, coarse_min_nodes=1000)
    Y, lam, info = laplacian_eigenmap(W, 4, p)
    assert info["lobpcg"] == "own" and info["converged"] and info["n_components"] == 2
    np.testing.assert_allclose(lam, _arpack_reference(W, 4, c=2), rtol=1e-9)
    half = idx.shape[0]
    assert np.abs(Y[:half].sum(axis=0)).max() < 1e-8
    assert np.abs(Y[half:].sum(axis=0)).max() < 1e-8


def test_block_vcycle_is_symmetric_positive_definite():
    # LOBPCG's theory wants a symmetric positive definite preconditioner; the block cycle smooths the same way
    # before and after the coarse correction
    from segment._eigen import _amg_preconditioner, _block_vcycle

    L = laplacian(_cross_graph())
    ml = _amg_preconditioner(L, 1e-4 * L.diagonal().max(), 0)
    assert len(ml.levels) >= 2
    M = _block_vcycle(ml, 0)
    X = np.random.default_rng(0).standard_normal((L.shape[0], 5))
    MX = M(X)
    G = X.T @ MX
    np.testing.assert_allclose(G, G.T, rtol=1e-9, atol=1e-9 * np.abs(G).max())
    assert np.linalg.eigvalsh(0.5 * (G + G.T)).min() > 0
    # a block is the same as its columns one at a time
    np.testing.assert_allclose(MX[:, 2], M(X[:, 2:3])[:, 0], rtol=1e-12, atol=1e-14)


def test_own_lobpcg_below_tol_is_checked():
    with pytest.raises(EigenbodyError, match="own_lobpcg_below_tol"):
        SegmentParams(own_lobpcg_below_tol=-1.0)
