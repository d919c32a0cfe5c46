"""Spline growing in eigenspace (paper Section 2.2).

Works on the scaled eigenspace ``Z = sqrt(n) Y`` (unit mean-square
coordinates). Everything here is plain arrays; the records are built in
``_segment.py``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from scipy.interpolate import BSpline, make_smoothing_spline
from scipy.linalg import get_lapack_funcs

from ._params import SegmentParams
from ._spread_trim import spread_prefix

__all__ = ["GrownChain", "grow_chains", "fit_curve", "resolution_params"]

_GBSV = get_lapack_funcs(("gbsv",), (np.zeros((1, 1)),))[0]  # float64 banded solve
try:  # the routine behind BSpline.design_matrix (private; the public call is the fallback)
    from scipy.interpolate._dierckx import data_matrix as _data_matrix
except ImportError:  # pragma: no cover - another scipy layout
    _data_matrix = None


def _design_matrix(x, t):
    """(n, n + 2) dense cubic B-spline design matrix: ``BSpline.design_matrix(x, t, 3).toarray()``."""
    n = x.shape[0]
    if _data_matrix is not None:
        try:
            data, offsets, _ = _data_matrix(x, t, 3, np.ones_like(x), False)
        except (TypeError, ValueError):  # pragma: no cover - another signature
            pass
        else:
            out = np.zeros((n, t.shape[0] - 4))
            out[np.arange(n)[:, None], np.asarray(offsets, np.int64)[:, None] + np.arange(4)] = data
            return out
    return BSpline.design_matrix(x, t, 3).toarray()


def _check_data_matrix() -> None:
    """Use the private routine only if it gives the public design matrix on a small example."""
    global _data_matrix
    if _data_matrix is None:
        return
    x = np.array([0.0, 0.1, 0.35, 0.5, 0.8, 1.0])
    t = np.concatenate((np.full(3, x[0]), x, np.full(3, x[-1])))
    try:
        same = np.array_equal(_design_matrix(x, t), BSpline.design_matrix(x, t, 3).toarray())
    except Exception:  # pragma: no cover - another scipy layout
        same = False
    if not same:  # pragma: no cover
        _data_matrix = None


_check_data_matrix()


@dataclass
class GrownChain:
    """One chain found by spline growing (internal, mutable while growing)."""

    seg_type: int
    nodes: np.ndarray  # (m,) int64
    site_t: np.ndarray  # (m,) float64, end 0 at min t
    start_node: int
    directions: list = field(default_factory=list)  # principal directions used (d,) each
    end_errors: list = field(default_factory=list)  # per growth step: (t_end, error, threshold)
    stop_reasons: list = field(default_factory=list)
    linearity: float = 0.0  # start cluster: s1^2 / sum s^2
    straightness: float = 0.0  # RMS residual about the chain's spline / its eigenspace length


def fit_curve(t: np.ndarray, X: np.ndarray, n_bins: int, lam: float | None = None):
    """Smoothing spline X(t) fitted to bin means of (t, X); returns a callable or None.

    Binning over t (equal-count bins) keeps the fit cheap for thousands of
    nodes; each bin mean is weighted by its node count.
    """
    m = t.size
    if m < 5:
        return None
    order = np.argsort(t, kind="stable")
    ts, Xs = t[order], X[order]
    nb = int(min(n_bins, max(5, m // 3)))
    edges = np.unique(np.linspace(0, m, nb + 1).astype(int))
    starts = edges[:-1]
    wb = np.diff(edges).astype(np.float64)
    tb = np.add.reduceat(ts, starts) / wb
    Xb = np.add.reduceat(Xs, starts, axis=0) / wb[:, None]
    t_lo, t_span = tb[0], max(tb[-1] - tb[0], 1e-300)
    tb = (tb - t_lo) / t_span
    keep = np.concatenate(([True], np.diff(tb) > 1e-9 * max(1.0, abs(tb[-1] - tb[0]))))
    tb, Xb, wb = tb[keep], Xb[keep], wb[keep]
    if tb.size < 5:
        return None
    try:
        if lam is None:
            spl = make_smoothing_spline(tb, Xb, w=wb / wb.mean(), lam=lam)
        else:
            spl = _smoothing_spline(tb, Xb, wb / wb.mean(), lam)
    except (ValueError, np.linalg.LinAlgError):
        return None
    return _Curve(spl, t_lo, t_span)


def _divided_diff_coeffs(X):
    """(m, k) coefficients of the divided differences of each row of X (m, k).

    The products are taken in the order of scipy's ``_coeff_of_divided_diff``
    loop, so each row matches it bit for bit.
    """
    k = X.shape[1]
    out = np.empty(X.shape)
    for i in range(k):
        pp = None
        for j in range(k):
            if j != i:
                f = X[:, i] - X[:, j]
                pp = f if pp is None else pp * f
        out[:, i] = 1.0 / pp
    return out


def _divided_diff_list(x):
    """``_divided_diff_coeffs`` of one short list of floats (Python floats: the same IEEE arithmetic)."""
    out = []
    for i, xi in enumerate(x):
        pp = 1.0
        for j, xj in enumerate(x):
            if j != i:
                pp *= xi - xj
        out.append(1.0 / pp)
    return out


def _smoothing_spline(x, y, w, lam: float):
    """``scipy.interpolate.make_smoothing_spline(x, y, w=w, lam=lam)`` for a given ``lam``, without its Python loops.

    The same arithmetic in the same order (coefficients bit-identical to
    scipy 1.17's on random inputs and on every fit of the open-pose
    segmentations): the B-spline
    design matrix read densely instead of by sparse indexing, and the
    penalty's divided-difference coefficients computed for all windows at
    once. ``make_smoothing_spline`` spends most of a 24-point fit in those
    two loops; spline growing fits hundreds of such splines.
    """
    x = np.ascontiguousarray(x, dtype=float)
    y = np.ascontiguousarray(y, dtype=float)
    w = np.ascontiguousarray(w)
    if np.any(x[1:] - x[:-1] <= 0):
        raise ValueError("x should be an ascending array")
    if np.any(w <= 0):
        raise ValueError("Invalid vector of weights")
    n = x.shape[0]
    if n <= 4:
        raise ValueError("x and y length must be at least 5")
    t = np.concatenate((np.full(3, x[0]), x, np.full(3, x[-1])))
    y_shape1 = y.shape[1:]
    if y_shape1 != ():
        y = y.reshape((n, -1))
    Xb = _design_matrix(x, t)
    X = np.zeros((5, n))
    r = np.arange(n - 4)
    for i in range(1, 4):
        X[i, 2:-2] = Xb[i + r, 3 + r]
    X[1, 1] = Xb[0, 0]
    X[2, :2] = ((x[2] + x[1] - 2 * x[0]) * Xb[0, 0], Xb[1, 1] + Xb[1, 2])
    X[3, :2] = ((x[2] - x[0]) * Xb[1, 1], Xb[2, 2])
    X[1, -2:] = (Xb[-3, -3], (x[-1] - x[-3]) * Xb[-2, -2])
    X[2, -2:] = (Xb[-2, -3] + Xb[-2, -2], (2 * x[-1] - x[-2] - x[-3]) * Xb[-1, -1])
    X[3, -2] = Xb[-1, -1]
    wE = np.zeros((5, n))
    xl = x.tolist()
    e3 = (_divided_diff_list(xl[:3]), _divided_diff_list(xl[-3:]))
    e4 = (_divided_diff_list(xl[:4]), _divided_diff_list(xl[-4:]))
    wE[2:, 0] = np.array(e3[0]) / w[:3]
    wE[1:, 1] = np.array(e4[0]) / w[:4]
    j = np.arange(2, n - 2)
    win = j[:, None] + np.arange(-2, 3)[None, :]
    wE[:, 2 : n - 2] = ((x[j + 2] - x[j - 2])[:, None] * _divided_diff_coeffs(x[win]) / w[win]).T
    wE[:-1, -2] = -np.array(e4[1]) / w[-4:]
    wE[:-2, -1] = np.array(e3[1]) / w[-3:]
    wE *= 6
    # scipy's solve_banded((2, 2), X + lam * wE, y), its checks kept: LAPACK gbsv
    A = X + lam * wE
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(y))):
        raise ValueError("array must not contain infs or NaNs")
    ab = np.zeros((7, n))
    ab[2:] = A
    _, _, c, info = _GBSV(2, 2, ab, y, overwrite_ab=True, overwrite_b=False)
    if info > 0:
        raise np.linalg.LinAlgError("singular matrix")
    if info < 0:
        raise ValueError(f"illegal value in {-info}-th argument of internal gbsv")
    c = c.reshape((c.shape[0], *y_shape1))
    c0, c1 = c[0:1, ...], c[1:2, ...]
    cm0, cm1 = c[-1:-2:-1, ...], c[-2:-3:-1, ...]
    c_ = np.concatenate((c0 * (t[5] + t[4] - 2 * t[3]) + c1,
                         c0 * (t[5] - t[3]) + c1,
                         c[1:-1, ...],
                         cm0 * (t[-4] - t[-6]) + cm1,
                         cm0 * (2 * t[-4] - t[-5] - t[-6]) + cm1))
    return BSpline.construct_fast(t, c_, 3, axis=0)


class _Curve:
    """A spline fitted in normalised t, called with the original t."""

    def __init__(self, spl, t_lo, t_span):
        self.spl, self.t_lo, self.t_span = spl, t_lo, t_span

    def __call__(self, t):
        return self.spl((np.asarray(t) - self.t_lo) / self.t_span)

    @property
    def t_range(self) -> tuple[float, float]:
        """The fitted range of t (first and last bin means); beyond it the spline extrapolates."""
        return float(self.t_lo), float(self.t_lo + self.t_span)

    def tangent(self, t):
        return self.spl.derivative()((np.asarray(t) - self.t_lo) / self.t_span)


def _unit(v):
    n = np.linalg.norm(v)
    return v / n if n > 0 else v


def _rotate_towards(u, v, angle):
    """Unit vector at ``angle`` from unit u in the plane of u and v, on v's side."""
    w = v - (v @ u) * u
    nw = np.linalg.norm(w)
    if nw < 1e-12:
        return u
    return np.cos(angle) * u + np.sin(angle) * (w / nw)


def _line_error(P, u):
    """RMS distance of points P (m, d) from the line through their mean along unit u."""
    Q = P - P.mean(axis=0)
    R = Q - np.outer(Q @ u, u)
    return float(np.sqrt(np.mean(np.sum(R * R, axis=1))))


# depth-excess tolerances (node spacings) of departures O and S that resolution_params holds in metres
EXCESS_FIELDS = ("fork_max_excess", "fork_max_end_excess", "junction_tol", "junction_max_end_excess")


def body_relative_spacing(p: SegmentParams, n_nodes: int | None) -> float | None:
    """The node spacing relative to the reference measured on the body: ``(reference_body_nodes / n_nodes) **
    (1/3)``, 1.0 within ``reference_body_tol`` of 1; None without a node count (2-D input) or with
    ``reference_body_nodes`` 0. The same for one body in any units."""
    if not p.reference_body_nodes > 0 or not n_nodes or n_nodes <= 0:
        return None
    f = float(p.reference_body_nodes / n_nodes) ** (1.0 / 3.0)
    return 1.0 if abs(f - 1.0) <= p.reference_body_tol else f


def relative_spacing(p: SegmentParams, spacing: float, n_nodes: int | None = None) -> float | None:
    """The node spacing relative to the reference (``reference_voxel_m``) that ``resolution_params`` keys on.

    With ``reference_body_rule="all"``, the body's (``body_relative_spacing``): the same in any units. Else
    (the metric rule) ``spacing / reference_voxel_m``, 1.0 within 1e-6 (a spacing estimated from points at the
    reference size is the reference).

    Parameters
    ----------
    p : SegmentParams
    spacing : float
        Node spacing in the points' units (the metric rule: metres).
    n_nodes : int, optional
        Nodes of the body (the largest connected component; 3-D voxels only).

    Returns
    -------
    float or None
        None where nothing is scaled whatever the spacing: ``reference_voxel_m`` 0 (off); the body rule without
        ``n_nodes`` (2-D input); the metric rule at a spacing of 1 or more above the reference (pixels, unit
        grids: not metres) or a spacing that is not positive.
    """
    ref = p.reference_voxel_m
    if not ref > 0:
        return None
    if p.reference_body_rule == "all":
        return body_relative_spacing(p, n_nodes)
    if not spacing > 0:
        return None
    if abs(spacing - ref) <= 1e-6 * ref:
        return 1.0
    if spacing > ref and spacing >= 1.0:
        return None
    return float(spacing) / ref


def resolution_params(p: SegmentParams, spacing: float, n_nodes: int | None = None) -> SegmentParams:
    """``p`` with its resolution-dependent thresholds rescaled to the node spacing (``reference_voxel_m``).

    The eigenmap itself converges with the voxel size (on synth bodies its eigenvalues over h^2 agree within
    10 % at 1.44, 2 and 2.5 cm, in the same order), but these thresholds do not:

    * ``end_error_threshold``: the end error is the mean distance in eigenspace of a step's new nodes from
      the end spline refitted with them (``_grow_one``). At a junction it rises more slowly on a finer
      lattice: a leg of the default subject at 1.44 cm reaches the crotch with end errors of 0.003-0.016 for
      some 40 steps and runs on up the pelvis below the 0.02 that stops it at 2 cm within 6 steps. Below the
      reference spacing the threshold is taken in proportion to the spacing, ``x spacing /
      reference_voxel_m`` (``end_trim_fraction`` is a fraction of it and follows).
    * ``EXCESS_FIELDS``: departures O and S compare the body's depth with a tube's, and these tolerances
      bound the excess in node spacings; an excess is a length, and in node spacings it shrinks in metres on
      a finer lattice (at 1.44 cm fork_chains found no fork on the T pose). Below the reference they are held
      in metres, ``x reference_voxel_m / spacing``.
    * ``step_fraction``, only with ``reference_step_scaling`` (off by default): a step adds ``step_fraction x N0`` nodes, and N0 (``n0_fraction`` of the nodes) grows
      as h^-3 while a limb's cross-section, the one layer of free nodes the step is drawn from, grows as h^-2:
      at 1.44 cm the step (50 nodes for subject 1) exceeds the calf's layer (45 voxels), takes the frontier's
      stale nodes behind the end with it, and the end error jumps (0.007 -> 0.055: the legs stopped below
      the knees). Below the reference it is taken in proportion to the spacing, ``x spacing /
      reference_voxel_m``, so that the step stays about the same share of a layer. Off by default: on the
      standard suite carved at 1.5 cm it lost 5 registrations and gained 2 (77 % -> 73 % registered).

    * ``end_trim_factor``, above the reference only, when ``reference_coarse_trim_factor`` is below it (off by
      default: 3) and, with ``reference_body_rule="coarse"`` (the default), only where the body is coarse in
      voxels too (``body_relative_spacing`` > 1: keyed on metres alone, the real David capture, 4.3 units tall
      and carved at 0.03 units, lost its raised arm; relative to his body that lattice is fine, 0.57): lowered
      to ``reference_coarse_trim_factor``. The end trim drops trailing steps whose error exceeds
      ``max(end_trim_fraction x threshold, end_trim_factor x median step error)``; on a coarser lattice a step
      of 0.5 N0 spans more of a limb's layers (2.5 of an arm's 8-voxel layers at 2.5 cm), and 3 x the chain's
      median step error kept the steps that had entered the shoulder or the pelvis (reach_up s3 at 2.5 cm: arms
      0.90 -> 1.00; the 24 open cases at trunk 0.87 with 2: 2.5 cm shifted 8 -> 11, 3 cm 9 -> 12, aligned 2.5
      cm 15 -> 14; standard suite carved at 2.5 cm: 3 registrations gained and none lost at its own grid phase,
      but over four grid phases label accuracy 80.5 -> 80.1 %, 7 gained and 7 lost, hence off).

    ``reference_body_rule="all"`` keys all of these on ``body_relative_spacing`` in place of ``spacing /
    reference_voxel_m`` (any units; opt-in: on synth bodies in metres it lost 3 of the 24 open cases at
    1.44 cm).

    Above the reference nothing else is scaled: at 2.5 cm the proportional threshold lost 3 of the 24 open
    cases and the metric tolerances lowered the trunk's mean purity (0.924 -> 0.907), where depth is
    quantised more coarsely than these tolerances. All are empirical, the identity at the reference
    (2 cm, where every default was measured) by construction.

    Parameters
    ----------
    p : SegmentParams
    spacing : float
        Node spacing in the points' units (the metric rule: metres for voxels; a spacing of 1 or more, as for
        pixels or a unit grid, is left unscaled).
    n_nodes : int, optional
        Nodes of the body (3-D), for ``reference_body_rule``: with ``"coarse"`` the coarse end trim applies only
        where the body's relative spacing (``body_relative_spacing``) is above the reference too; with
        ``"all"`` every rule keys on it in place of ``spacing / reference_voxel_m``, so that the same body
        gives the same parameters in any units. Without it, the coarse trim is not applied under ``"coarse"``
        and nothing is scaled under ``"all"``.

    Returns
    -------
    SegmentParams
        ``p`` itself when nothing is scaled, else a copy with those fields scaled.
    """
    f = relative_spacing(p, spacing, n_nodes)
    if f is None or f == 1.0:
        return p
    if f > 1.0:
        if p.reference_coarse_trim_factor >= p.end_trim_factor:
            return p  # the coarse factor off
        if p.reference_body_rule == "coarse":
            fb = body_relative_spacing(p, n_nodes)
            if fb is None or fb <= 1.0:
                return p  # coarse in metres, not relative to the body (David at 0.03 units: 0.57)
        return replace(p, end_trim_factor=p.reference_coarse_trim_factor)
    step = p.step_fraction * f if p.reference_step_scaling else p.step_fraction
    return replace(p, end_error_threshold=p.end_error_threshold * f, step_fraction=step,
                   **{k: getattr(p, k) / f for k in EXCESS_FIELDS})


def fit_window(p: SegmentParams, n0: int) -> int:
    """Size of the growing end's local cluster (principal direction, end error): ``window_factor`` x N0, at least 5."""
    return max(5, int(round(p.window_factor * n0)))


def start_cluster(Z: np.ndarray, free: np.ndarray, x0: int, n0: int) -> np.ndarray:
    """The N0 free nodes nearest node ``x0`` in eigenspace (``x0`` itself left out).

    ``Z`` (n, d) scaled eigenspace coordinates; ``free`` (n,) bool. Returns
    up to ``n0`` node indices (int64), nearest first (ties in index order).
    """
    pool = np.flatnonzero(free)
    dist = np.linalg.norm(Z[pool] - Z[x0], axis=1)
    cluster = pool[np.argsort(dist, kind="stable")[: n0 + 1]]
    return cluster[cluster != x0][:n0]


def _start_directions(Z, x0_node, cluster, p: SegmentParams):
    """PCA of the start cluster about x0: Type 1 (one direction) or Type 2 (two).

    Returns (linearity, [(direction, member nodes), ...]).
    """
    x0 = Z[x0_node]
    D = Z[cluster] - x0
    _, s, Vt = np.linalg.svd(D, full_matrices=False)
    lin = float(s[0] ** 2 / max(np.sum(s**2), 1e-300))
    ua = Vt[0]
    ub = Vt[1] if Vt.shape[0] > 1 else np.zeros_like(ua)
    # Directions of the cluster's nodes in the plane of the two principal components.
    P2 = np.c_[D @ ua, D @ ub]
    r = np.linalg.norm(P2, axis=1)
    far = r > 1e-9
    if not np.any(far):
        return lin, []
    # two-means on the unit circle, started from the extreme angles along ua
    c = np.array([[1.0, 0.0], [-1.0, 0.0]])
    U2 = P2 / np.maximum(r, 1e-300)[:, None]
    for _ in range(10):
        lab = np.argmax(U2 @ c.T, axis=1)
        for g in range(2):
            if np.any(lab == g):
                c[g] = _unit(U2[lab == g].mean(axis=0))
    frac = np.bincount(lab[far], minlength=2) / max(far.sum(), 1)
    cosang = float(np.clip(c[0] @ c[1], -1, 1))
    sep = np.degrees(np.arccos(cosang))
    if frac.min() >= p.type2_min_fraction and sep >= p.type2_min_angle_deg:
        out = []
        lins = []
        for g in range(2):
            u = _unit(c[g, 0] * ua + c[g, 1] * ub)
            out.append((u, cluster[lab == g]))
            # each arm of the V must be 1-D on its own (the V as a whole is not)
            sg = np.linalg.svd(D[lab == g], compute_uv=False)
            lins.append(float(sg[0] ** 2 / max(np.sum(sg**2), 1e-300)))
        return min(lins), out
    u = _unit(ua * np.sign(np.sum(D @ ua)) if np.sum(D @ ua) != 0 else ua)
    return lin, [(u, cluster)]


def _mark_neighbours(W, nodes, mask):
    """Set mask at the graph neighbours of ``nodes`` (W csr)."""
    ind = _neighbours(W, nodes)
    mask[ind] = True
    return ind


def _neighbours(W, nodes):
    """Column indices of the csr rows ``nodes`` of W, concatenated (with repeats)."""
    nodes = np.asarray(nodes, np.int64)
    starts = W.indptr[nodes]
    lens = W.indptr[nodes + 1] - starts
    total = int(lens.sum())
    if total == 0:
        return np.zeros(0, W.indices.dtype)
    offs = np.repeat(starts - (np.cumsum(lens) - lens), lens)
    return W.indices[offs + np.arange(total)]


def _grow_one(Z, W, x0_node, u0, seed_nodes, free, p: SegmentParams, n0, rec: GrownChain):
    """Grow one spline from x0 along u0. Returns (nodes, t) with t >= 0 increasing outwards."""
    x0 = Z[x0_node]
    nodes = [np.asarray(seed_nodes, np.int64)]
    t_all = [(Z[seed_nodes] - x0) @ u0]
    taken = np.zeros(Z.shape[0], bool)
    taken[seed_nodes] = True
    taken[x0_node] = True
    frontier = np.zeros(Z.shape[0], bool)
    if W is not None:
        _mark_neighbours(W, np.concatenate(([x0_node], np.asarray(seed_nodes, np.int64))), frontier)
    # the candidate pool (free, not taken, on the frontier when W is given), kept up to date
    pool = free & ~taken & frontier if W is not None else free & ~taken
    u = u0
    anchor = x0
    tau = 0.0
    step = max(3, int(round(p.step_fraction * n0)))
    window = fit_window(p, n0)
    step_err = []  # end error of each accepted step, to trim the junction's onset at the end
    spl_next = None
    while True:
        t_cat = np.concatenate(t_all)
        n_cat = np.concatenate(nodes)
        t_max = float(t_cat.max())
        win = np.argsort(t_cat)[-window:]
        # the spline refitted with the last step's nodes serves as this step's end spline
        spl = spl_next if spl_next is not None else fit_curve(t_cat[win], Z[n_cat[win]], p.spline_knots,
                                                              p.smoothing_lam)
        spl_next = None
        end = spl(t_max) if spl is not None else Z[n_cat[win]].mean(axis=0)
        # direction update when the spline's end tangent has turned away from u
        if spl is not None:
            tan = _unit(spl.tangent(t_max))
            if np.degrees(np.arccos(np.clip(tan @ u, -1, 1))) > p.turn_angle_deg:
                Pw = Z[n_cat[win]]
                _, _, Vt = np.linalg.svd(Pw - Pw.mean(axis=0), full_matrices=False)
                ut = Vt[0] * np.sign(Vt[0] @ u) if Vt[0] @ u != 0 else Vt[0]
                e_k = _line_error(Pw, u)
                e_k1 = _line_error(Pw, ut)
                theta_m = np.radians(p.theta_max_deg) * e_k / max(e_k + p.theta_error_factor * e_k1, 1e-300)
                if np.arccos(np.clip(ut @ u, -1, 1)) > theta_m:
                    ut = _rotate_towards(u, ut, theta_m)
                anchor = end
                tau = t_max
                u = _unit(ut)
                rec.directions.append(u)
        # candidates: the free nodes nearest the growing end
        cand_pool = np.flatnonzero(pool)
        if cand_pool.size == 0:
            rec.stop_reasons.append("no free nodes left")
            break
        dist = np.linalg.norm(Z[cand_pool] - end, axis=1)
        k = min(step, cand_pool.size)
        sel = cand_pool[np.argpartition(dist, k - 1)[:k]]
        t_new = tau + (Z[sel] - anchor) @ u
        # end error: residual of the new nodes from the spline refitted with them
        if p.end_error_mode == "refit":
            t_try = np.concatenate((t_cat[win], t_new))
            n_try = np.concatenate((n_cat[win], sel))
            spl2 = fit_curve(t_try, Z[n_try], p.spline_knots, p.smoothing_lam)
        else:
            spl2 = spl
        if spl2 is None:
            res = np.linalg.norm(Z[sel] - end, axis=1)
        else:
            res = np.linalg.norm(Z[sel] - spl2(np.clip(t_new, None, t_max) if spl2 is spl else t_new), axis=1)
        err = float(np.mean(res))
        t_w = t_cat[win]
        extent = float(t_w.max() - t_w.min())
        rel = err / max(extent, 1e-12)
        rec.end_errors.append((t_max, err, extent, rel))
        if err > p.end_error_threshold and rel > p.end_error_relative_threshold and n_cat.size >= window:
            rec.stop_reasons.append(
                f"end error {err:.3g} > {p.end_error_threshold:.3g} (relative {rel:.3g} > {p.end_error_relative_threshold:.3g})"
            )
            break
        nodes.append(sel)
        t_all.append(t_new)
        step_err.append(err)
        if p.end_error_mode == "refit" and spl2 is not None:
            spl_next = spl2
        taken[sel] = True
        pool[sel] = False
        if W is not None:
            nb = _mark_neighbours(W, sel, frontier)
            pool[nb] = free[nb] & ~taken[nb]
    # trim the onset of the junction: trailing steps whose error already rose
    # above end_trim_fraction * threshold (the first entry holds the seeds)
    base = float(np.median(step_err)) if step_err else 0.0
    trim = max(p.end_trim_fraction * p.end_error_threshold, p.end_trim_factor * base)
    k = len(step_err)
    while k > 0 and step_err[k - 1] > trim:
        k -= 1
    if k < len(step_err):
        rec.stop_reasons.append(f"trimmed {len(step_err) - k} end step(s) with error > {trim:.3g}")
        nodes, t_all = nodes[: k + 1], t_all[: k + 1]
    n_cat = np.concatenate(nodes)
    t_cat = np.concatenate(t_all)
    return n_cat, t_cat


def _chain_spread(Z, nodes, t, p: SegmentParams) -> float:
    """RMS distance of a chain's nodes from its d-D spline, over the spline's eigenspace length."""
    spl = fit_curve(t, Z[nodes], p.spline_knots, p.smoothing_lam)
    if spl is None:
        return np.inf
    res = np.linalg.norm(Z[nodes] - spl(t), axis=1)
    ts = np.linspace(t.min(), t.max(), 64)
    length = float(np.sum(np.linalg.norm(np.diff(spl(ts), axis=0), axis=1)))
    return float(np.sqrt(np.mean(res**2)) / max(length, 1e-12))


def grow_chains(
    Z: np.ndarray, params: SegmentParams, W=None, progress=None, n_ref: int | None = None,
    norm_fallback: bool = False,
) -> tuple[list[GrownChain], str, list]:
    """Grow chains until few nodes are left or no 1-D start cluster is found.

    Parameters
    ----------
    Z : (n, d) float64
        Scaled eigenspace coordinates.
    params : SegmentParams
    W : (n, n) sparse csr, optional
        The grid graph; with ``params.grow_on_graph`` candidates must touch the chain in it.
    progress : callable(n_chains, n_free), optional
    n_ref : int, optional
        Node count that the size thresholds refer to (default n).
    norm_fallback : bool
        When no chain is grown because the start-norm gate stops growing, measure the gate again against
        the norm at rank ``start_norm_fallback_rank * N0`` (``SegmentParams.start_norm_fallback_rank``; the
        segmentation's first round only).

    Returns
    -------
    chains : list of GrownChain
    reason : str
        Why growing stopped.
    attempts : list of (start node, linearity, chain size, spread, stop reasons)
        Every start tried, kept or not.
    """
    p = params
    n = Z.shape[0]
    n_ref = n if n_ref is None else int(n_ref)  # node count the size thresholds refer to
    n0_floor = p.n0 if p.n0_max_fraction <= 0 else min(p.n0, max(3, int(round(p.n0_max_fraction * n_ref))))
    n0 = max(n0_floor, int(round(p.n0_fraction * n_ref)))
    free = np.ones(n, bool)
    tried = np.zeros(n, bool)
    chains: list[GrownChain] = []
    norms = np.linalg.norm(Z, axis=1)
    norm_max = float(norms.max()) if n else 0.0
    fell_back = False
    fallback_note = ""
    reason = ""
    attempts: list = []  # (start node, linearity, chain size, spread) of every start tried
    while True:
        if free.sum() <= p.unassigned_fraction * n_ref:
            reason = f"unassigned fraction {free.sum() / n_ref:.3f} <= {p.unassigned_fraction}"
            break
        if len(chains) >= p.max_segments:
            reason = f"reached max_segments={p.max_segments}"
            break
        if free.sum() < n0:
            reason = f"fewer than N0={n0} nodes left"
            break
        cand = np.flatnonzero(free & ~tried)
        if cand.size == 0:
            reason = "no start node with a strong 1-D structure left"
            break
        x0 = int(cand[np.argmax(norms[cand])])
        if norms[x0] < p.start_norm_fraction * norm_max:
            k = int(round(p.start_norm_fallback_rank * n0))
            if norm_fallback and not chains and not fell_back and 0 < k < n:
                # nothing grown: a localised mode's few nodes may hold the largest norms; measure the gate
                # against the norm at rank k instead
                fell_back = True
                norm_max = float(np.sort(norms)[::-1][k])
                fallback_note = (f"norm reference lowered to the norm at rank {k} (no chain grown against the "
                                 f"largest norm, {float(norms.max()):.3g}); ")
                continue
            reason = f"no start node with a strong 1-D structure left (norm below {p.start_norm_fraction} of the largest)"
            break
        if len(attempts) >= p.max_attempts:
            reason = f"no strong 1-D structure in {p.max_attempts} start attempts"
            break
        cluster = start_cluster(Z, free, x0, n0)
        lin, dirs = _start_directions(Z, x0, cluster, p)
        if lin < p.linearity_min or not dirs:
            attempts.append((x0, lin, 0, np.nan, []))
            tried[cluster] = True
            tried[x0] = True
            continue
        seg_type = 2 if len(dirs) == 2 else 1
        rec = GrownChain(seg_type=seg_type, nodes=np.zeros(0, np.int64), site_t=np.zeros(0), start_node=x0)
        parts = []
        busy = free.copy()
        for k, (u0, members) in enumerate(dirs):
            avail = busy.copy()
            for j, (_, other) in enumerate(dirs):
                if j > k:
                    avail[other] = False  # the other half's start nodes are reserved for it
            nn, tt = _grow_one(Z, W if params.grow_on_graph else None, x0, u0, members, avail, p, n0, rec)
            busy[nn] = False
            parts.append((nn, tt))
        if seg_type == 1:
            nodes = np.r_[x0, parts[0][0]]
            t = np.r_[0.0, parts[0][1]]
        else:
            nodes = np.r_[x0, parts[0][0], parts[1][0]]
            t = np.r_[0.0, -parts[0][1], parts[1][1]]
        nodes, first = np.unique(nodes, return_index=True)
        t = t[first]
        spread = _chain_spread(Z, nodes, t, p)
        if (spread > p.max_chain_spread and seg_type == 1 and p.spread_trim_min_fraction > 0
                and norms[x0] >= p.spread_trim_min_norm * norm_max):
            # a chain widened at its attached end (a hand on a thigh): keep its 1-D part (departure Q)
            sel = spread_prefix(Z, nodes, t, p.max_chain_spread, max(n0, p.min_segment_fraction * n_ref),
                                p.spread_trim_min_fraction, p.spread_trim_step, _chain_spread, p)
            if sel is not None:
                tried[nodes] = True
                spread = _chain_spread(Z, nodes[sel], t[sel], p)  # the part that certifies the chain
                if p.spread_trim_keep_chain:
                    rec.stop_reasons.append(f"spread above {p.max_chain_spread}: kept the whole chain, its "
                                            f"first {sel.size} of {nodes.size} nodes pass")
                else:
                    rec.stop_reasons.append(f"spread above {p.max_chain_spread}: kept the first "
                                            f"{sel.size} of {nodes.size} nodes")
                    nodes, t = nodes[sel], t[sel]
        attempts.append((x0, lin, int(nodes.size), spread, rec.stop_reasons))
        if nodes.size < max(n0, p.min_segment_fraction * n_ref) or spread > p.max_chain_spread:
            # not a segment: never start from these nodes again, leave them free
            tried[nodes] = True
            continue
        rec.linearity = lin
        rec.straightness = spread
        rec.nodes = nodes
        rec.site_t = t - t.min()
        free[nodes] = False
        chains.append(rec)
        if progress is not None:
            progress(len(chains), int(free.sum()))
    return chains, fallback_note + reason, attempts
