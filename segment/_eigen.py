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


_JACOBI_OMEGA = 4.0 / 3.0  # damped Jacobi weight, over the estimated spectral radius of D^-1 A
_JACOBI_SWEEPS = 2  # pre- and post-smoothing sweeps of the block V-cycle (1 and 3 measured no faster, docs)
_OWN_TOL_FACTOR = 0.5  # our LOBPCG aims at this fraction of the acceptance tolerance (the check is after)


def _block_vcycle(ml, seed: int):
    """A V-cycle on the pyamg hierarchy ``ml`` that treats a block of vectors at once.

    pyamg's own cycle (``ml.aspreconditioner``) smooths with symmetric
    Gauss-Seidel one vector at a time; here every level smooths the whole
    (n, k) block with damped Jacobi (``_JACOBI_SWEEPS`` sweeps before and
    after the coarse correction, weight ``_JACOBI_OMEGA / rho`` with ``rho``
    the spectral radius of ``D^-1 A`` from a seeded power iteration), so each
    sweep is one sparse matrix-block product. The coarsest level is solved
    exactly (Cholesky; pseudo-inverse if that fails). The cycle is symmetric,
    and positive definite for the shifted Laplacian, as LOBPCG wants.

    Returns
    -------
    callable
        ``M(R)``: (n, k) float64 -> (n, k) float64, an approximation of
        ``(L + shift I)^-1 R``.
    """
    import scipy.linalg as sla_dense

    rng = np.random.default_rng(seed)
    levels = []
    for lv in ml.levels[:-1]:
        A = lv.A.tocsr()
        dinv = 1.0 / A.diagonal()
        v = rng.standard_normal(A.shape[0])
        rho = 1.0
        for _ in range(15):  # power iteration on D^-1 A (a lower bound; converges within a few per cent)
            v = dinv * (A @ v)
            rho = float(np.linalg.norm(v))
            v /= rho
        levels.append((A, (_JACOBI_OMEGA / (1.05 * rho)) * dinv[:, None], lv.P.tocsr(), lv.R.tocsr()))
    Ac = ml.levels[-1].A.toarray()
    try:
        chol = sla_dense.cho_factor(Ac)

        def coarse(b):
            return sla_dense.cho_solve(chol, b)
    except np.linalg.LinAlgError:  # pragma: no cover - the shifted Laplacian's levels are positive definite
        Cinv = np.linalg.pinv(Ac)

        def coarse(b):
            return Cinv @ b

    def smooth(A, wd, b, x):
        for _ in range(_JACOBI_SWEEPS):
            x = wd * b if x is None else x + wd * (b - A @ x)
        return x

    def cycle(i, b):
        if i == len(levels):
            return coarse(b)
        A, wd, P, R = levels[i]
        x = smooth(A, wd, b, None)
        x = x + P @ cycle(i + 1, R @ (b - A @ x))
        return smooth(A, wd, b, x)

    return lambda R: cycle(0, np.asarray(R, dtype=np.float64))


def _orthonormal(V: np.ndarray, against: np.ndarray | None) -> np.ndarray:
    """(n, k') orthonormal basis of span(V) orthogonal to the orthonormal columns of ``against``.

    Columns are normalised before the Gram matrix is formed (residuals of
    converged and unconverged vectors differ by orders of magnitude), then
    orthonormalised through the Gram matrix's eigendecomposition (SVQB),
    dropping directions with a relative singular value below 1e-5. A second
    pass is made only when the first lost more than four digits.
    """
    for _ in range(2):
        n_in = np.linalg.norm(V, axis=0)
        if against is not None and against.shape[1]:
            V = V - against @ (against.T @ V)
        nrm = np.linalg.norm(V, axis=0)
        ok = nrm > 1e-14 * max(float(n_in.max(initial=0.0)), 1e-300)
        V = V[:, ok] / nrm[ok]
        if V.shape[1] == 0:
            return V
        s, U = np.linalg.eigh(V.T @ V)
        keep = s > 1e-10 * s.max()
        V = V @ (U[:, keep] / np.sqrt(s[keep]))
        if np.sqrt(s[keep].min()) * (nrm[ok] / n_in[ok]).min() > 1e-4:
            break
    return V


def _lobpcg_wanted(L, X, M, B, d: int, residual_tol: float, maxiter: int):
    """LOBPCG for the smallest eigenpairs of L that stops when the d wanted ones have converged.

    scipy's ``lobpcg`` stops only when every vector of its block has
    converged, the ``extra_vectors`` too, which converge slowest: at a
    residual of 1e-6 on a 60k-voxel body the six wanted pairs were there after
    about 12 of scipy's iterations, the two extra ones after 15 and 27. This
    iteration carries the same block ``X`` (d wanted + extra columns),
    preconditions only the columns not yet converged (soft locking) with ``M``
    applied to the whole block at once, keeps the basis ``[X, W, P]``
    orthonormal, and stops when
    the first d residuals ``||L x - theta x||`` are below
    ``_OWN_TOL_FACTOR * residual_tol * theta_d`` (``theta_d``, the current
    Ritz value, bounds ``lambda_d`` from above). Every iterate is kept
    orthogonal to ``B`` (the null space).

    Returns
    -------
    vals : (m,) float64
        Ritz values, ascending.
    vecs : (n, m) float64
        Orthonormal Ritz vectors.
    iterations : int
        Preconditioned updates made (at most ``maxiter``).
    """
    X = _orthonormal(X - B @ (B.T @ X), None)
    AX = L @ X
    theta, C = np.linalg.eigh(0.5 * (X.T @ AX + AX.T @ X))
    X, AX = X @ C, AX @ C
    m = X.shape[1]
    d = min(d, m)
    P = np.zeros((X.shape[0], 0))
    it = 0  # preconditioned updates made
    while True:
        R = AX - X * theta
        res = np.linalg.norm(R, axis=0)
        tol = _OWN_TOL_FACTOR * residual_tol * max(float(theta[d - 1]), 1e-300)
        if np.all(res[:d] <= tol) or it >= maxiter:
            break
        it += 1
        active = res > tol
        Wb = M(R[:, active])
        Wq = _orthonormal(Wb - B @ (B.T @ Wb), X)
        S = np.hstack([Wq, _orthonormal(P, np.hstack([X, Wq]))]) if P.shape[1] else Wq
        if S.shape[1] == 0:  # no new direction: no progress is possible
            break
        AS = L @ S
        Hxs = AX.T @ S
        Hss = S.T @ AS
        H = np.block([[np.diag(theta), Hxs], [Hxs.T, 0.5 * (Hss + Hss.T)]])
        th, C = np.linalg.eigh(H)
        theta, C = th[:m], C[:, :m]
        Pn, APn = S @ C[m:], AS @ C[m:]
        X, AX = X @ C[:m] + Pn, AX @ C[:m] + APn
        P = Pn[:, active]
    return theta, X, it


def _own_lobpcg(params: SegmentParams) -> bool:
    """Whether the LOBPCG solve is our own block iteration (``_lobpcg_wanted``) rather than scipy's."""
    return params.residual_tol < params.own_lobpcg_below_tol


def _solve_lobpcg(L, B, d, params):
    n = L.shape[0]
    m = min(d + params.extra_vectors, n - B.shape[1] - 1)
    shift = params.amg_shift * float(L.diagonal().max())
    ml = _amg_preconditioner(L, shift, params.seed)
    mu, Xc = _coarse_problem(L, ml, B, m, params.seed)
    if params.coarse_start and n >= params.coarse_min_nodes and Xc.shape[1] == m:
        X = Xc
    else:
        X = np.random.default_rng(params.seed).standard_normal((n, m))
    if _own_lobpcg(params):
        return _lobpcg_wanted(L, X, _block_vcycle(ml, params.seed), B, d, params.residual_tol,
                              params.lobpcg_maxiter)
    M = ml.aspreconditioner(cycle="V")
    # LOBPCG's tol is absolute on residual norms: aim below the acceptance
    # tolerance (relative to lambda_d, bounded above by mu_d).
    tol_abs = 0.3 * params.residual_tol * float(mu[min(d, mu.size) - 1])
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
    next solver is tried (LOBPCG -> ARPACK -> dense). Below
    ``own_lobpcg_below_tol`` the LOBPCG solve is our own block iteration,
    which stops when the d wanted pairs have converged
    (:func:`_lobpcg_wanted`); at and above it, scipy's ``lobpcg``.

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
        ``residuals`` (d,), ``tol_abs``, ``iterations``, ``seconds``,
        ``lobpcg`` (``"own"`` or ``"scipy"`` when the solver is LOBPCG, else None).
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
                lobpcg=("own" if _own_lobpcg(params) else "scipy") if solver == "lobpcg" else None,
            )
            return fix_signs(Y), lam, info
    raise EigenbodyError(
        f"laplacian_eigenmap: no solver converged on a graph of {n} nodes: {info['tried']}"
    )
