"""Cut back a grown chain whose eigen-curve widens towards its attached end (departure Q).

A hand resting on a thigh (``bow``, ``arms_crossed``, ``arms_at_sides`` of small subjects) widens
the leg's curve in eigenspace where it is touched: the chain is a pure leg, but its spread (RMS
distance from its own d-D spline over the spline's length) is 0.009-0.013, above
``max_chain_spread`` (0.006), and the whole leg is rejected. Instead, when the chain starts at the far
end of eigenspace (``spread_trim_min_norm``) and a long enough part of it from the free end (smallest
site values, at least ``spread_trim_min_fraction`` of its nodes) passes, that part certifies it: the
whole chain is kept (``spread_trim_keep_chain``, default) or that part alone.
"""

from __future__ import annotations

import numpy as np

__all__ = ["spread_prefix"]


def spread_prefix(Z: np.ndarray, nodes: np.ndarray, t: np.ndarray, max_spread: float, min_size: float,
                  min_fraction: float, step: float, spread_fn, params) -> np.ndarray | None:
    """The longest prefix (by site value) of a chain whose spread is at most ``max_spread``.

    Parameters
    ----------
    Z : (n, d) float64
        Scaled eigenspace coordinates.
    nodes : (m,) int64
        The chain's nodes.
    t : (m,) float64
        Their site values (increasing from the free end).
    max_spread : float
        ``SegmentParams.max_chain_spread``.
    min_size : float
        Fewest nodes a kept prefix may hold.
    min_fraction : float
        Shortest prefix tried, as a fraction of the chain's nodes.
    step : float
        Fraction of the chain's nodes removed per try.
    spread_fn : callable(Z, nodes, t, params) -> float
        The spread measure of the acceptance test.
    params : SegmentParams

    Returns
    -------
    (k,) int64 or None
        Indices into ``nodes`` of the prefix kept (sorted by t), or None when no prefix passes.
    """
    order = np.argsort(t, kind="stable")
    m = order.size
    f = 1.0 - step
    while f >= min_fraction - 1e-9:
        k = int(round(f * m))
        if k < min_size:
            return None
        sel = order[:k]
        if spread_fn(Z, nodes[sel], t[sel], params) <= max_spread:
            return sel
        f -= step
    return None
