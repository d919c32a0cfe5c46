"""The neighbourhood graph: neighbour counts, weights, components, input checks."""

import numpy as np
import pytest

from capture import EigenbodyError
from segment import build_graph, connected_components


def _cube(m):
    return np.argwhere(np.ones((m, m, m), bool)).astype(np.int64)


@pytest.mark.parametrize("conn, centre, corner", [(6, 6, 3), (18, 18, 6), (26, 26, 7)])
def test_neighbour_counts_on_a_cube(conn, centre, corner):
    idx = _cube(3)
    W = build_graph(idx, conn)
    deg = np.asarray((W > 0).sum(axis=1)).ravel()
    i_centre = int(np.flatnonzero((idx == 1).all(axis=1))[0])
    i_corner = int(np.flatnonzero((idx == 0).all(axis=1))[0])
    assert deg[i_centre] == centre
    assert deg[i_corner] == corner
    assert (W != W.T).nnz == 0
    assert W.diagonal().sum() == 0


@pytest.mark.parametrize("conn", [6, 18, 26])
def test_edge_count_matches_brute_force(conn, rng):
    occ = rng.random((7, 6, 5)) < 0.6
    idx = np.argwhere(occ).astype(np.int64)
    rng.shuffle(idx)
    W = build_graph(idx, conn)
    d = np.abs(idx[:, None, :] - idx[None, :, :])
    order = {6: 1, 18: 2, 26: 3}[conn]
    brute = (d.max(axis=2) == 1) & ((d > 0).sum(axis=2) <= order)
    assert np.array_equal(W.toarray() > 0, brute)


def test_2d_connectivity():
    idx = np.argwhere(np.ones((3, 3), bool)).astype(np.int64)
    assert build_graph(idx, 4).nnz == 2 * 12
    assert build_graph(idx, 8).nnz == 2 * (12 + 8)


def test_distance_weights():
    idx = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [1, 1, 1]])
    W = build_graph(idx, 26, weights="distance").toarray()
    assert W[0, 1] == pytest.approx(1.0)
    assert W[0, 2] == pytest.approx(1 / np.sqrt(2))
    assert W[0, 3] == pytest.approx(1 / np.sqrt(3))
    # anisotropic spacing: weight = smallest spacing / centre distance
    W = build_graph(idx, 26, weights="distance", spacing=(1.0, 2.0, 1.0)).toarray()
    assert W[1, 2] == pytest.approx(0.5)


def test_components_sorted_by_size():
    a = _cube(2)  # 8 nodes
    b = _cube(3) + 10  # 27 nodes, far away
    c = np.array([[30, 30, 30]])
    n, lab = connected_components(build_graph(np.r_[a, b, c], 26))
    assert n == 3
    assert np.all(lab[8:35] == 0) and np.all(lab[:8] == 1) and lab[35] == 2


def test_bad_input():
    with pytest.raises(EigenbodyError, match="unique"):
        build_graph(np.array([[0, 0, 0], [0, 0, 0]]))
    with pytest.raises(EigenbodyError, match="connectivity"):
        build_graph(np.zeros((1, 3), int), 8)
    with pytest.raises(EigenbodyError, match="integer"):
        build_graph(np.zeros((2, 3)) + 0.5)
    with pytest.raises(EigenbodyError, match="shape"):
        build_graph(np.zeros((2, 4), int))
