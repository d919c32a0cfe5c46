"""The Laplacian eigenmap: the d eigenvectors of L = D - W with the smallest non-zero eigenvalues."""

from __future__ import annotations

import time
import warnings

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla

from capture import EigenbodyError

from ._graph import connected_components
from ._params import SegmentParams

__all__ = ["laplacian", "laplacian_eigenmap", "eigen_residuals", "fix_signs", "blas_threads"]


def laplacian(W: sp.spmatrix) -> sp.csr_matrix:
    """L = D - W (csr float64) of a symmetric adjacency matrix."""
    W = sp.csr_matrix(W, dtype=np.float64)
    deg = np.asarray(W.sum(axis=1)).ravel()
    return (sp.diags(deg) - W).tocsr()


def eigen_residuals(L: sp.spmatrix, Y: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """(d,) float64 residual norms ||L y_j - lambda_j y_j|| of unit eigenvector columns."""
    return np.linalg.norm(L @ Y - Y * lam[None, :], axis=0)


def fix_signs(Y: np.ndarray) -> np.ndarray:
    """Flip columns to a deterministic sign.

    A column's sign makes its third moment ``sum(y^3)`` positive (the long
    tail, e.g. a limb's free end, is positive). When that moment vanishes
    (to ``1e-3 / sqrt(n)``, as for the antisymmetric modes of a symmetric
    shape) the sign makes ``y . r`` positive for a fixed pseudo-random vector
    ``r`` (seeded, one entry per node): robust to solver noise, unlike the
    sign of the largest entry, which ties under symmetry.
    """
    Y = np.array(Y, dtype=np.float64, copy=True)
    n = Y.shape[0]
    r = np.random.default_rng(20240611).standard_normal(n)
    for j in range(Y.shape[1]):
        y = Y[:, j]
        m3 = float(np.sum(y**3)) * np.sqrt(n)
        s = m3 if abs(m3) > 1e-3 else float(y @ r)
        if s < 0:
            Y[:, j] = -y
    return Y


def _null_basis(W: sp.spmatrix) -> np.ndarray:
    """(n, c) orthonormal indicator vectors of the c connected components (L's null space)."""
    c, lab = connected_components(W)
    n = W.shape[0]
    B = np.zeros((n, c))
    B[np.arange(n), lab] = 1.0
    return B / np.sqrt(B.sum(axis=0))


def _finish(L, vals, vecs, B, d):
    """Drop null-space vectors, orthonormalise, sort, and keep d pairs."""
    vecs = vecs - B @ (B.T @ vecs)
    norms = np.linalg.norm(vecs, axis=0)
    keep = norms > 1e-6
    vals, vecs = vals[keep], vecs[:, keep] / norms[keep]
    # Rayleigh-Ritz inside the returned subspace: exact orthonormality, sorted.
    Q, _ = np.linalg.qr(vecs)
    H = Q.T @ (L @ Q)
    lam, U = np.linalg.eigh(0.5 * (H + H.T))
    Y = Q @ U
    return lam[:d], Y[:, :d]


def _solve_dense(L, B, d):
    lam, V = np.linalg.eigh(L.toarray())
    c = B.shape[1]
    return lam[c : c + d], V[:, c : c + d], 0


def _solve_arpack(L, B, d, tol, seed):
    n = L.shape[0]
    c = B.shape[1]
    k = min(d + c, n - 1)
    sigma = -1e-3 * float(L.diagonal().max())
    v0 = np.random.default_rng(seed).standard_normal(n)
    # ARPACK's tol is on the Ritz values of the shift-inverted operator; the
    # residual on L is checked by the caller.
    vals, vecs = sla.eigsh(L, k=k, sigma=sigma, which="LM", tol=tol, v0=v0)
    order = np.argsort(vals)
    return vals[order], vecs[:, order], 0


def _amg_preconditioner(L, shift, seed: int):
    """pyamg smoothed-aggregation hierarchy of ``L + shift I``, the same on every call.

    pyamg estimates the spectral radius that scales its prolongation smoother
    from an unseeded ``np.random.rand`` start, so without a seed the
    hierarchy (and LOBPCG's result, by ~1e-9 on its vectors) changed from
    call to call. The global numpy RNG is seeded for the build and restored
    after it.
    """
    import pyamg

    A = (L + shift * sp.identity(L.shape[0], format="csr")).tocsr()
    state = np.random.get_state()  # noqa: NPY002 - pyamg draws from the legacy global RNG
    np.random.seed(seed)  # noqa: NPY002
    try:
        ml = pyamg.smoothed_aggregation_solver(A, max_coarse=max(10, min(500, A.shape[0] // 8)))
    finally:
        np.random.set_state(state)  # noqa: NPY002
    return ml


def _coarse_problem(L, ml, B, m, seed):
    """Eigenpairs of the Galerkin problem on the first AMG aggregation level.

    With the smoothed prolongator P (n x n_agg), solve P^T L P x = mu P^T P x
    and prolongate: X = P x. By Courant-Fischer mu_j >= lambda_j, so mu is a
    safe scale for the tolerance; X is a good LOBPCG starting block.
    """
    agg = ml.levels[0].P.tocsc()  # (n, n_agg) smoothed prolongator
    Lc = (agg.T @ L @ agg).tocsc()
    Mc = (agg.T @ agg).tocsc()
    nc = Lc.shape[0]
    c = B.shape[1]
    k = min(m + c, nc - 2)
    sigma = -1e-3 * float(Lc.diagonal().max() / Mc.diagonal().max())
    v0 = np.random.default_rng(seed).standard_normal(nc)
    vals, vecs = sla.eigsh(Lc, k=k, M=Mc, sigma=sigma, which="LM", tol=1e-4, v0=v0)
    order = np.argsort(vals)
    vals, vecs = vals[order][c:], vecs[:, order][:, c:]
    X = agg @ vecs
    X = X - B @ (B.T @ X)
    return vals, X


def _solve_lobpcg(L, B, d, params):
    n = L.shape[0]
    m = min(d + params.extra_vectors, n - B.shape[1] - 1)
    shift = params.amg_shift * float(L.diagonal().max())
    ml = _amg_preconditioner(L, shift, params.seed)
    M = ml.aspreconditioner(cycle="V")
    mu, Xc = _coarse_problem(L, ml, B, m, params.seed)
    # LOBPCG's tol is absolute on residual norms: aim below the acceptance
    # tolerance (relative to lambda_d, bounded above by mu_d).
    tol_abs = 0.3 * params.residual_tol * float(mu[min(d, mu.size) - 1])
    if params.coarse_start and n >= params.coarse_min_nodes and Xc.shape[1] == m:
        X = Xc
    else:
        X = np.random.default_rng(params.seed).standard_normal((n, m))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # LOBPCG warns on non-convergence; we check residuals
        vals, vecs, hist = sla.lobpcg(
            L, X, M=M, Y=B, tol=tol_abs, maxiter=params.lobpcg_maxiter, largest=False,
            retResidualNormsHistory=True,
        )
    return vals, vecs, len(hist)


def blas_threads(params: SegmentParams):
    """Context limiting BLAS threads to ``params.blas_threads`` (no-op when None or threadpoolctl is missing)."""
    import contextlib

    if params.blas_threads is None:
        return contextlib.nullcontext()
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - threadpoolctl comes with scikit-learn
        return contextlib.nullcontext()
    return threadpool_limits(limits=int(params.blas_threads), user_api="blas")


def laplacian_eigenmap(
    W: sp.spmatrix,
    n_dims: int | None = None,
    params: SegmentParams | None = None,
) -> tuple[np.ndarray, np.ndarray, dict]:
    """The Laplacian eigenmap Y of a graph: L Y = Y diag(lambda), Y^T Y = I.

    The constant vector of each connected component (L's null space) is
    skipped; the d eigenvectors with the smallest non-zero eigenvalues are
    returned, in ascending eigenvalue order, with signs fixed by
    :func:`fix_signs`.

    The solver is chosen by graph size (``params.solver == "auto"``): dense
    ``eigh`` up to ``dense_max_nodes``, ARPACK shift-invert up to
    ``arpack_max_nodes``, LOBPCG with a pyamg smoothed-aggregation
    preconditioner (on L + shift I) above. Each result is accepted when every
    residual ``||L y - lambda y|| <= residual_tol * lambda_d``; otherwise the
    next solver is tried (LOBPCG -> ARPACK -> dense).

    Parameters
    ----------
    W : (n, n) sparse
        Symmetric non-negative adjacency.
    n_dims : int, optional
        d; defaults to ``params.n_dims``.
    params : SegmentParams, optional

    Returns
    -------
    Y : (n, d) float64
        Orthonormal columns.
    eigenvalues : (d,) float64
    info : dict
        ``solver`` (the one whose result was kept), ``tried`` (list),
        ``residuals`` (d,), ``tol_abs``, ``iterations``, ``seconds``.
    """
    params = params or SegmentParams()
    with blas_threads(params):
        return _eigenmap(W, n_dims, params)


def _eigenmap(W, n_dims, params):
    d = int(n_dims if n_dims is not None else params.n_dims)
    if not sp.issparse(W) or W.shape[0] != W.shape[1]:
        raise EigenbodyError(f"W: expected a square sparse adjacency matrix, got {type(W).__name__}")
    n = W.shape[0]
    L = laplacian(W)
    B = _null_basis(W)
    if n - B.shape[1] < d:
        raise EigenbodyError(
            f"laplacian_eigenmap: a graph of {n} nodes in {B.shape[1]} components has only "
            f"{n - B.shape[1]} non-zero eigenvalues, {d} were asked for"
        )
    if params.solver == "auto":
        first = "dense" if n <= params.dense_max_nodes else "arpack" if n <= params.arpack_max_nodes else "lobpcg"
    else:
        first = params.solver
    chain = {"lobpcg": ["lobpcg", "arpack", "dense"], "arpack": ["arpack", "dense"], "dense": ["dense"]}[first]
    if n > 5000:  # a dense fallback would need n^2 doubles (200 MB at 5000 nodes)
        chain = [s for s in chain if s != "dense"] or ["arpack"]
    info: dict = {"tried": [], "n_nodes": n, "n_components": B.shape[1]}
    t0 = time.perf_counter()
    lam_scale = None
    for solver in chain:
        try:
            if solver == "dense":
                vals, vecs, it = _solve_dense(L, B, d)
            elif solver == "arpack":
                vals, vecs, it = _solve_arpack(L, B, d, tol=min(1e-6, params.residual_tol * 1e-3), seed=params.seed)
            else:
                vals, vecs, it = _solve_lobpcg(L, B, d, params)
            lam, Y = _finish(L, np.asarray(vals), np.asarray(vecs), B, d)
        except (sla.ArpackNoConvergence, sla.ArpackError, np.linalg.LinAlgError, RuntimeError, ValueError) as exc:
            info["tried"].append({"solver": solver, "error": f"{type(exc).__name__}: {exc}"})
            continue
        if lam.size < d:
            info["tried"].append({"solver": solver, "error": f"returned {lam.size} of {d} vectors"})
            continue
        res = eigen_residuals(L, Y, lam)
        lam_scale = max(float(lam[-1]), 1e-12)
        tol_abs = params.residual_tol * lam_scale
        ok = bool(np.all(res <= tol_abs))
        info["tried"].append({"solver": solver, "max_residual": float(res.max()), "iterations": it, "ok": ok})
        if ok or solver == chain[-1]:
            info.update(
                solver=solver, residuals=res, tol_abs=tol_abs, iterations=it, converged=ok,
                seconds=time.perf_counter() - t0,
            )
            return fix_signs(Y), lam, info
    raise EigenbodyError(
        f"laplacian_eigenmap: no solver converged on a graph of {n} nodes: {info['tried']}"
    )
