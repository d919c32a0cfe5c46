"""The same body in other units (millimetres, or 0.01 of a metre) gives the same segmentation as in metres.

Real captures are not always in metres (a COLMAP model is up to scale; the ETH David statue is 4.3 units tall).
With ``reference_body_rule="all"`` (opt-in) the resolution rules of ``reference_voxel_m`` key on the body's size in voxels
(its node count), not on the node spacing in metres, so a body voxelised at 1.44 cm (where the end-error threshold
and O's and S's tolerances are rescaled) or at 2.5 cm (where the coarse end trim applies when it is on) is
segmented identically in any units. The metric rule (``"off"``, and ``"coarse"``, the default, below the
reference) does not: in millimetres a
1.44 cm lattice has a spacing of 14.4, which it takes for pixels and leaves unscaled, and at 0.01 of a metre it
takes 0.000144 for a lattice 139 times finer than 2 cm.
"""

from dataclasses import replace

import numpy as np
import pytest

from segment import SegmentParams, segment_nodes
from segment._segment import end_distance_units
from segment._spline import body_relative_spacing, relative_spacing, resolution_params

BODY = SegmentParams(reference_body_rule="all")  # reference_body_nodes: the default subject at 2 cm (7400)
UNITS = (1000.0, 0.01)  # millimetres; 0.01 of a metre


def _same(a, b):
    assert a.ok and b.ok, (a.message, b.message)
    assert np.array_equal(a.segment_id, b.segment_id)
    assert np.allclose(a.site_t, b.site_t, equal_nan=True)
    assert [s.nodes.tolist() for s in a.segments] == [s.nodes.tolist() for s in b.segments]
    assert a.info["resolution_scaled"] == b.info["resolution_scaled"]


@pytest.mark.parametrize(("voxel_size_m", "params"), [
    (0.0144, BODY),  # below the reference: the threshold x 0.72, the tolerances / 0.72
    (0.025, replace(BODY, reference_coarse_trim_factor=2.0)),  # above: the coarse end trim (on here)
], ids=["1.44cm", "2.5cm-coarse-trim"])
def test_body_rule_segments_identically_in_any_units(shapes, voxel_size_m, params):
    idx, pts, _ = shapes.synth_body("t_pose", voxel_size_m, None)
    metres = segment_nodes(idx, pts, params)
    rel = metres.info["resolution_relative_spacing"]
    assert rel == pytest.approx(voxel_size_m / 0.02, rel=0.02)  # the default body: the same as the metric rule
    scaled = metres.info["resolution_scaled"]
    if voxel_size_m < 0.02:
        assert scaled["end_error_threshold"] == pytest.approx(params.end_error_threshold * rel)
    else:
        assert scaled["end_trim_factor"] == 2.0
    for s in UNITS:
        other = segment_nodes(idx, s * pts, params)
        assert other.info["resolution_relative_spacing"] == rel
        _same(metres, other)


def test_body_rule_end_graph_in_other_units(shapes):
    # end_distance_m (0.10) taken as metres at 0.01 of a metre would be 500 voxels of 2.5 cm, every pair of ends
    # joined; the body rule takes it relative to the body (segment.end_distance_units), so the joins are the same
    idx, pts, _ = shapes.synth_body("t_pose", 0.025, None)
    a = segment_nodes(idx, pts, BODY).end_graph.connections
    assert a  # the limbs meet the trunk
    for s in UNITS:
        b = segment_nodes(idx, s * pts, BODY).end_graph.connections
        assert [(c.a, c.b) for c in a] == [(c.a, c.b) for c in b], s
        assert np.allclose([c.probability for c in a], [c.probability for c in b], rtol=1e-6, atol=1e-9), s
        assert np.allclose([c.gap_world_m for c in a], [c.gap_world_m / s for c in b], rtol=1e-6, atol=1e-12), s


def test_end_distance_in_units():
    # the default body (7400 nodes) at 2 cm: 0.10 m in metres, 100 in millimetres; the metric rules as given
    p = SegmentParams()
    assert end_distance_units(BODY, 0.02, 7400) == pytest.approx(0.10)
    assert end_distance_units(BODY, 20.0, 7400) == pytest.approx(100.0)
    assert end_distance_units(BODY, 0.02, 7400, dims=2) == p.end_distance_m  # pixels: as given
    assert end_distance_units(p, 20.0, 7400) == p.end_distance_m  # the metric rule: as given, whatever the units
    # a body 8 times the reference's node count (twice as fine in voxels): a metre is twice as many voxels
    assert end_distance_units(BODY, 0.01, 8 * 7400) == pytest.approx(0.10)
    assert end_distance_units(BODY, 0.02, 8 * 7400) == pytest.approx(0.20)


def test_metric_rule_depends_on_the_units():
    # the body rule: one relative spacing for one body whatever its units; the metric rule: one per unit
    p, n = SegmentParams(), 14200  # about the default body's node count at 1.44 cm
    body = replace(p, reference_body_rule="all")
    assert {relative_spacing(body, 0.0144 * s, n) for s in (1.0, *UNITS)} == {relative_spacing(body, 0.0144, n)}
    assert relative_spacing(p, 0.0144, n) == pytest.approx(0.72)
    assert relative_spacing(p, 14.4, n) is None  # millimetres: taken for pixels, unscaled
    assert relative_spacing(p, 0.000144, n) == pytest.approx(0.0072)  # 0.01 m: taken for a far finer lattice
    assert resolution_params(p, 14.4, n) is p


def test_body_rule_reference_and_its_tolerance():
    body = replace(BODY, reference_coarse_trim_factor=3.0)  # the coarse trim off (3 = end_trim_factor)
    assert relative_spacing(body, 0.02, 7408) == 1.0  # within reference_body_tol: nothing is scaled
    assert resolution_params(body, 0.02, 7172) is body  # the default body's smallest pose at 2 cm
    assert resolution_params(body, 0.02, None) is body  # 2-D input (no node count): unscaled
    assert relative_spacing(body, 0.02, 8 * 7400) == pytest.approx(0.5)
    assert body_relative_spacing(body, 8 * 7400) == pytest.approx(0.5)
    half = resolution_params(body, 123.0, 8 * 7400)  # any spacing, any units: the body decides
    assert half.end_error_threshold == pytest.approx(0.5 * body.end_error_threshold)
    assert half.junction_tol == pytest.approx(2 * body.junction_tol)
    coarse = replace(body, reference_coarse_trim_factor=2.0)
    assert resolution_params(coarse, 1e-4, 7400 // 8).end_trim_factor == 2.0
    assert resolution_params(body, 1e-4, 7400 // 8) is body  # the coarse factor off


def test_coarse_trim_needs_a_body_coarse_in_voxels():
    # reference_body_rule="coarse" (default): above 2 cm in metres the end trim's factor is lowered (3 -> 2, off
    # by default) only where the body is coarse in voxels too
    assert SegmentParams().reference_coarse_trim_factor >= SegmentParams().end_trim_factor  # off by default
    p = SegmentParams(reference_coarse_trim_factor=2.0)
    assert p.reference_body_rule == "coarse"
    assert resolution_params(p, 0.025, 3800).end_trim_factor == p.reference_coarse_trim_factor  # default body
    assert resolution_params(p, 0.03, 40186) is p  # ETH David carved at 0.03 units: relative spacing 0.57
    assert resolution_params(p, 0.025, None) is p  # no body measure: not applied
    assert resolution_params(p, 0.025, 7400) is p  # a body as fine in voxels as the reference
    assert resolution_params(p, 25.0, 3800) is p  # millimetres: the metric rule takes it for pixels
    # below the reference the metric rule alone decides, whatever the body
    assert resolution_params(p, 0.0144, 3800) == resolution_params(p, 0.0144, 40000)
