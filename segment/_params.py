"""The segment stage's parameters: the only place their defaults are written."""

from __future__ import annotations

from dataclasses import asdict, dataclass

from capture import EigenbodyError

__all__ = ["SegmentParams"]


@dataclass(frozen=True)
class SegmentParams:
    """Every parameter of the segment stage (graph, eigenmap, spline growing, end graph).

    Eigenspace quantities (``*_eig``) are measured in the *scaled* eigenspace
    ``Z = sqrt(n) * Y``, in which each coordinate has unit mean square over the
    nodes; that makes the thresholds independent of the number of nodes.
    """

    # --- neighbourhood graph -------------------------------------------------------
    connectivity: int = 26
    """Grid neighbourhood: 6, 18 or 26 in 3-D (faces, +edges, +corners); 4 or 8 in 2-D."""
    weights: str = "unit"
    """Edge weights: ``"unit"`` (W_ij = 1, the paper) or ``"distance"`` (1 / centre distance in node spacings)."""

    strand_max_degree: int = 2
    """Nodes peeled off repeatedly while they have at most this many grid neighbours left (one-node-thin strands
    of a carve) are left out of the eigenmap and of growing; afterwards they are leftovers (departure J; 0: off)."""

    # --- Laplacian eigenmap --------------------------------------------------------
    n_dims: int = 6
    """d: number of eigenvectors kept (the paper sets it near the number of chains: 6)."""
    solver: str = "auto"
    """``"auto"`` (by graph size), ``"arpack"`` (eigsh shift-invert), ``"lobpcg"`` (AMG) or ``"dense"``."""
    dense_max_nodes: int = 600
    """Graphs with at most this many nodes are solved densely (numpy eigh)."""
    arpack_max_nodes: int = 3000
    """Graphs up to this many nodes use ARPACK shift-invert; larger ones LOBPCG + AMG."""
    residual_tol: float = 1e-6
    """Accept an eigenpair when ||L y - lambda y|| <= residual_tol * lambda_d (lambda_d: the largest kept).

    Relative to lambda_d, not to the spectrum's width: the kept eigenvalues are
    about 1e-3 of max(D_ii), so a width-relative tolerance would accept noise.
    1e-6 is a converged solve: on 38 bodies (synth at 2 and 1.44 cm, three carves)
    its segmentation is that of another converged solve (own or scipy LOBPCG at
    1e-6 or 1e-8) up to mirror ties, and it costs no more than scipy's lobpcg
    at 1e-2 did (our own LOBPCG, ``own_lobpcg_below_tol``; alternating A/B of the
    whole segmentation: -2 % at 2 cm, -6 % at 1.44 cm and on carves, the eigen
    solve +5-7 % at 1.44 cm). Looser ones move boundaries by up to 1.2 % of the nodes (ARI
    0.964 at 1e-2, 0.988 at 1e-4); tests/segment/test_segment.py and
    docs/segment.md section 2.
    """
    lobpcg_maxiter: int = 300
    """LOBPCG iteration limit before falling back to ARPACK."""
    amg_shift: float = 1e-4
    """Diagonal shift (relative to max D_ii) making L positive definite for the AMG preconditioner."""
    coarse_start: bool = True
    """Start LOBPCG from the eigenvectors of the first AMG aggregation level (Galerkin problem), prolongated."""
    coarse_min_nodes: int = 2000
    """Use the coarse-grid start only for graphs of at least this many nodes."""
    extra_vectors: int = 2
    """Additional eigenvectors LOBPCG carries in its block (better convergence; dropped after)."""
    own_lobpcg_below_tol: float = 1e-2
    """For ``residual_tol`` below this, LOBPCG is segment's own block iteration (``_eigen._lobpcg_wanted``): it
    stops when the d wanted pairs converge (scipy's ``lobpcg`` also waits for the ``extra_vectors``) and applies
    a block Jacobi V-cycle on the same AMG hierarchy; at 1e-6 on 60k voxels 10 iterations instead of 27, the
    solve 1.9x faster (docs/segment.md "Speed"), so the default ``residual_tol`` uses it. At or above it
    scipy's ``lobpcg`` (the path of the former default 1e-2). 0: always scipy's; inf: always our own."""
    blas_threads: int | None = 1
    """BLAS threads while solving and growing: the blocks are small, and extra threads only
    contend (10x slower setup measured on a shared 2-core machine). None keeps the default."""
    seed: int = 0
    """Seed of random starting vectors (results are deterministic)."""

    # --- spline growing (paper Section 2.2) --------------------------------------
    n0: int = 40
    """N0: nodes in the starting cluster, also the minimum size of a segment."""
    n0_fraction: float = 0.004
    """N0 is at least this fraction of the nodes (so it scales with voxel size)."""
    n0_max_fraction: float = 0.015
    """... and ``n0`` (the floor) is lowered to this fraction of the nodes where that is smaller: a small body
    (a child carved at 2 cm, 1500 voxels) has arms of 45-60 voxels, which a 40-node start cluster nearly
    fills, and they are never grown (departure L; 0: off)."""
    step_fraction: float = 0.5
    """Nodes added per propagation step, as a fraction of N0."""
    window_factor: float = 2.0
    """The growing end's local cluster (principal direction, end error) holds window_factor * N0 nodes."""
    theta_max_deg: float = 15.0
    """theta_M: largest turn between successive principal directions (degrees)."""
    theta_error_factor: float = 10.0
    """The 10 in theta_m = theta_M e_k / (e_k + 10 e_{k+1})."""
    turn_angle_deg: float = 10.0
    """Recompute the principal direction when the spline's end tangent leaves it by this angle."""
    start_norm_fraction: float = 0.3
    """Starts are nodes of largest eigenspace norm; stop when the best left is below this fraction of the largest."""
    start_norm_fallback_rank: float = 2.0
    """When a round grows no chain at all because the start-norm gate stopped it, measure the gate again against
    the norm of the node at rank this x N0 instead of the largest (0 = off). A localised eigenmode (a loosely
    attached blob: held-out t_pose s7's carve, one foot, 80 % of the 6th eigenvector's energy in 50 nodes) holds
    the largest norms, no start there is 1-D, and every limb end lies below 0.3 of it: the frame was not
    segmented. Only segmentations that grew nothing change."""
    max_attempts: int = 40
    """Give up a round after this many start clusters (kept or rejected)."""
    type2_min_fraction: float = 0.25
    """Type 2 when at least this fraction of the start cluster lies on each side of the start node."""
    type2_min_angle_deg: float = 60.0
    """... and the two half-clusters' directions differ by at least this angle (a V, not a line)."""
    end_error_threshold: float = 0.02
    """Stop growing when the new nodes' mean residual from the end spline exceeds this (scaled eigenspace units)."""
    end_error_relative_threshold: float = 0.01
    """... and (both must hold) the end error divided by the t-extent of the end window exceeds this (0: the paper's test alone)."""
    reference_voxel_m: float = 0.02
    """Node spacing (metres) at which the defaults were measured (2 cm); on finer lattices two kinds of threshold
    are rescaled to the node spacing h (``_spline.resolution_params``), at and above it none (0: off).
    ``end_error_threshold`` is taken in proportion, ``x h / reference_voxel_m``: at a junction the end error
    rises more slowly on finer lattices (a leg at 1.44 cm ran on up the pelvis below 0.02). The depth-excess
    tolerances of departures O and S written in node spacings (``fork_max_excess``, ``fork_max_end_excess``,
    ``junction_tol``, ``junction_max_end_excess``) are held in metres, ``x reference_voxel_m / h``: they bound
    how much deeper the body is than a tube, a length (at 1.44 cm fork_chains found no fork). Empirical
    scalings, the identity at 2 cm by construction. Exact voxels, the 24 open cases, six-chain test at trunk
    0.87 / 0.90 / 0.93 / 0.95, off -> on: aligned 1.44 cm 10 / 9 / 6 / 6 -> 21 / 21 / 15 / 10 (trunk mean
    0.887 -> 0.931), 1.44 cm shifted (1, 1, 1) cm 8 / 8 / 4 / 1 -> 10 / 9 / 7 / 5, aligned 1.7 cm 14 / 13 / 9 /
    7 -> 17 / 16 / 13 / 10; 2 cm and every 2 cm lattice identical; 2.5 cm unchanged (there the proportional
    threshold 0.025 lost 3 cases at 0.87 and the metric tolerances lowered the trunk mean 0.924 -> 0.907, so
    nothing is scaled above the reference). Standard suite carved at 1.5 cm (one grid phase), mirror-invariant
    label accuracy / registered / joint median: 83.6 % / 73 % / 28.7 mm -> 83.7 % / 77 % / 24.9 mm (O and S
    do not reach register: the threshold alone gives the same). docs/segment.md, "Resolution"."""
    reference_step_scaling: bool = False
    """... below ``reference_voxel_m`` also take ``step_fraction`` in proportion to the node spacing: a step of
    0.5 N0 (N0 = n0_fraction n grows as h^-3) outgrows a limb's one-voxel layer (h^-2) and takes stale frontier
    nodes (at 1.44 cm subject 1's legs stopped below the knee). Off by default: exact voxels at 1.44 cm shifted
    (1, 1, 1) cm 10 / 9 / 7 / 5 -> 18 / 18 / 13 / 6 of the 24 open cases, aligned 21 / 21 / 15 / 10 -> 20 / 18 /
    10 / 6, the segmentation about twice as slow; on the standard suite carved at 1.5 cm registered 77 % -> 73 %
    (5 registrations lost: arms_at_sides s4, hands_clasped s3, hand_on_knee s1, leg_raised s4, noisy sit s3; 2
    gained: stand s3, leg_raised s1), joint median 24.9 -> 25.1 mm."""
    reference_coarse_trim_factor: float = 3.0
    """Above ``reference_voxel_m`` (a coarser lattice), ``end_trim_factor`` is lowered to this
    (``_spline.resolution_params``; at or below the reference nothing changes; ``end_trim_factor`` (3) or more:
    off, the default), and with ``reference_body_rule="coarse"`` (the default) only where the body is coarse in
    voxels too (``reference_body_nodes``). The end trim drops the trailing steps whose error exceeds
    ``max(end_trim_fraction x threshold, end_trim_factor x the chain's median step error)``; on a coarse
    lattice a step (0.5 N0 = 20 nodes) spans more of a limb's layers (2.5 of an arm's 8-voxel layers at 2.5
    cm, 1.6 at 2 cm), and 3 x the median kept the steps that had entered the shoulder or the pelvis (reach_up
    s3 at 2.5 cm: arms 0.90 -> 1.00). Exact voxels, the 24 open cases, six-chain test at trunk 0.87 / 0.90 /
    0.93 / 0.95, 3 -> 2 (with the body gate): aligned 2.5 cm 15 / 14 / 12 / 8 -> 14 / 14 / 12 / 8, 2.5 cm
    shifted (1, 1, 1) cm 8 / 7 / 6 / 4 -> 11 / 9 / 5 / 4, aligned 3 cm 9 / 9 / 7 / 4 -> 12 / 12 / 10 / 6; 2 cm
    and below identical by construction. Standard suite carved at 2.5 cm at its own grid phase, mirror-invariant
    label accuracy / registered / joint median 81.0 % / 57 % / 39.2 mm -> 81.3 % / 63 % / 40.0 mm (strict 78.8 %
    / 53 % / 41.0 mm -> 78.7 % / 57 % / 41.8 mm; 3 registrations gained, none lost), **but over its four grid
    phases it loses**: 80.5 % / 62 % / 41.0 mm -> 80.1 % / 62 % / 41.6 mm (strict 77.6 % -> 77.3 %; 7
    registrations gained, 7 lost). So it stays off (3.0). Keyed on metres alone it also lost the raised left arm
    of the real ETH David capture (a statue 4.3 units tall carved at 0.03 units, finer relative to the body than
    2 cm is for a person: P 0.84 -> 0.69); the body gate now leaves David alone (relative spacing 0.57), so
    turning it on (2) for a coarse capture is safe there. docs/segment.md, "Above 2 cm: the end trim"."""
    reference_body_nodes: float = 7400.0
    """The body's size in voxels at ``reference_voxel_m``, as a node count: the default synth subject
    voxelised at 2 cm has 7172-7422 nodes over its 18 poses (7408 in the T pose). The node spacing relative to
    the reference, measured on the body, is ``(reference_body_nodes / n) ** (1/3)`` with n the nodes of the
    largest component (3-D only), the same in any units (a COLMAP model is up to scale). The node count is the
    measure because it is a volume: across the 18 poses of one synth subject (exact voxels) its cube root
    varies by 0.3-0.6 % (coefficient of variation), where the largest node depth (the distance transform)
    varies by 0.4-3 % and the stature in voxels along the principal axis by 12 %; over the 20 clean carves of
    each standard-suite subject at 2 cm, 1.1-1.5 % against 7.5-9 % (the 99th percentile of depth: 2.3-5.3 %;
    contact poses fill the hull) and 10-12 %. Between subjects it varies with their size and girth
    (standard suite at 2 cm: 0.85 for s1, 1.0 for s4, 1.1 for s2, 1.65 for the child s3). Used as
    ``reference_body_rule`` says. docs/segment.md, "Voxel size"."""
    reference_body_rule: str = "coarse"
    """What the body's relative spacing (``reference_body_nodes``) decides. ``"off"``: nothing (the rules key on
    the node spacing in metres alone). ``"coarse"`` (default): the coarse end trim (``reference_coarse_trim_factor``, off by
    default) applies only where the body's relative spacing is also above ``1 + reference_body_tol``; everything
    else keys on metres, so this is the same as ``"off"`` at 2 cm and below by construction (and everywhere
    while the trim is off), and with the trim on the real David capture carved at 0.03 units (relative spacing
    0.57) keeps its raised arm. ``"all"``: every rule keys on the
    body, in place of ``spacing / reference_voxel_m``, so a body is segmented identically in metres,
    millimetres or any units (tests/segment/test_units.py). Opt-in, because it is not a net gain on synth bodies
    in metres: against ``"coarse"``, the 24 open cases at 1.44 cm (trunk 0.87 / 0.90 / 0.93 / 0.95) 20 / 20 /
    14 / 9 -> 17 / 17 / 12 / 6 (subject 2's arms keep the shoulder at a threshold x 0.80 in place of x 0.72);
    standard suite carved at 1.5 cm (with the coarse trim off), label accuracy / registered / joint median 83.5 % /
    76 % / 24.8 mm -> 83.3 % / 74 % / 25.6 mm; at 2 cm, where subjects other than the default are scaled too, four grid phases
    84.09 % / 74.7 % / 28.1 mm -> 84.15 % / 76.2 % / 27.9 mm and held out 84.75 % / 76.7 % / 26.1 mm ->
    84.73 % / 80.0 % / 27.0 mm (strict scores); the David capture registers (P 0.84 -> 0.90) but its hanging
    right hand goes to the right leg."""
    reference_body_tol: float = 0.03
    """A body's relative spacing within this of 1 counts as the reference: the default subject's poses at 2 cm
    give 0.996-1.011."""
    end_trim_fraction: float = 0.5
    """After stopping, drop trailing steps whose end error exceeded this fraction of the threshold (junction onset)."""
    end_trim_factor: float = 3.0
    """... and exceeded this multiple of the chain's median step error."""
    end_error_mode: str = "refit"
    """``"refit"``: residual of the new nodes from the spline refitted with them; ``"predict"``: from the spline before."""
    smoothing_lam: float | None = 1e-4
    """Smoothing-spline penalty lambda, for site values normalised to [0, 1] over the fitted window.

    None lets make_smoothing_spline choose it by GCV (about 30x slower).
    """
    grow_on_graph: bool = True
    """Only nodes adjacent in the grid graph to the growing chain are candidates (departure; see docs)."""
    contact_edge_ratio: float = 4.0
    """Cut a grid edge whose eigenspace length exceeds this multiple of the larger local gradient of its two
    nodes (median edge length there), and re-embed: two surfaces touching, a hand on a hip (departure G; 0: off)."""
    contact_max_passes: int = 3
    """... at most this many cut-and-re-embed passes."""
    contact_grow_ratio: float = 1.5
    """... edges within ``contact_grow_hops`` grid hops of a contact (both nodes) whose length over the local
    gradient exceeds this are cut with it: a hand lying against the hip over many voxels has a few edges above
    ``contact_edge_ratio`` and many at 2-4 beside them (departure G, wide contacts; 0: off). At 1.5 walk of
    random_subject(3) gets six pure chains (exact voxels: the hand + hip chain 1:0.57(143) is gone, arm
    4:1.00(197), trunk 0.842 -> 0.875); the only one of 80 synth cases that changes, and no standard-suite case
    changes (with ``contact_grow_across_only``; docs/segment.md, G)."""
    contact_grow_hops: int = 1
    """... that neighbourhood, in grid hops from the contact edges' nodes (0: off)."""
    contact_grow_across_only: bool = True
    """... the neighbourhood is cut only where it divides a chain grown after the narrow cut that holds both
    nodes of a cut edge into two pieces of at least N0 nodes each (it grew across the contact through the
    edges left beside the cut ones: walk, random_subject(3), whose hand + hip chain holds 3 of the 4 cut edges
    and falls into 82 + 61 nodes); then the contacts are cut again with the neighbourhood from the uncut
    graph, re-embedded and grown again. Applied wherever a contact is found instead, the wide cut costs the
    standard suite 0.4 points of label accuracy (walk s4 0.858 -> 0.815, sit s4 0.729 -> 0.515, kneel s2 0.615
    -> 0.516: 44-124 edges cut on those carves) and changes run s2 and crouch s2 on exact voxels; with the
    first half of the gate alone (a chain holds a cut edge) stand s4 loses 1.1 points (its leg chain holds a
    cut edge but stays whole under the wide cut)."""
    clasp_split: bool = True
    """Split a grown Type 1 chain that is two limbs joined at their tips (clasped hands: the loop's far end is
    the contact, and growing from it takes both forearms as one chain) into its two limbs, each a Type 1 chain
    with its free end at the contact (departure P, ``segment/_contact.py``). Standard suite: hands_clasped
    registered correctly in 3 of 4 frames (0 before), no other frame changed."""
    clasp_end_fraction: float = 0.3
    """... the share of the chain's nodes, at its attached end (largest site values), that is tested."""
    clasp_min_share: float = 0.25
    """... two limbs when that zone is two connected pieces, the smaller holding at least this share of it ..."""
    clasp_min_flatness: float = 3.5
    """... or when it is one plate (a visual hull fills the V between the forearms): at least this many times
    wider than thick across the chain's axis (clasped forearms 3.6-5.1; limbs, heads 1.0-3.3) ..."""
    clasp_min_widening: float = 1.5
    """... and at least this many times wider than the chain's free end zone (a V opening from the contact)."""
    spline_knots: int = 24
    """The d-D spline is fitted to at most this many bins of nodes (means over t), for speed."""
    linearity_min: float = 0.9
    """A start cluster has strong 1-D structure when s1^2/(s1^2+s2^2+...) >= this (PCA variances)."""
    max_chain_spread: float = 0.006
    """A grown chain is kept only when the RMS distance of its nodes from its d-D spline is below this
    fraction of the spline's eigenspace length (a strong 1-D structure; departure, see docs)."""
    spread_trim_min_fraction: float = 0.3
    """A Type 1 chain that fails ``max_chain_spread`` is still kept when its longest part from the free end
    that passes holds at least this fraction of its nodes (a leg widened in eigenspace where a hand rests on
    its thigh: bow, arms_crossed, arms_at_sides; departure Q); 0 rejects the whole chain (departure C)."""
    spread_trim_step: float = 0.05
    """... the fraction of the chain's nodes given back per try."""
    spread_trim_min_norm: float = 0.9
    """... only for a chain whose start has at least this fraction of the largest norm in eigenspace (the
    longest limbs' free ends: on the standard suite's carves the legs trimmed start at 0.98-1.00, while
    head chains mixed with the arms start at 0.59-0.68 and their passing prefixes are impure, 0.43-0.45)."""
    spread_trim_keep_chain: bool = True
    """... keep the whole chain when such a part passes (it certifies the limb; the widened rest is its thigh:
    the legs kept whole are 0.96-1.00 pure); False keeps that part alone (the thigh goes to the trunk)."""
    unassigned_fraction: float = 0.03
    """Stop when fewer than this fraction of the nodes is unassigned."""
    max_segments: int = 16
    """Hard cap on the number of segments grown."""
    max_rounds: int = 1
    """Rounds of growing; after each, the unassigned nodes are re-embedded (own eigenmap) and grown again (departure)."""
    thin_part_radius_m: float = 0.0
    """Thin parts (departure F): after growing, before the remainder becomes a segment, the free nodes thinner
    than a radius (not covered by any ball of that radius that fits inside the nodes) form candidate
    pieces, split off as segments: limbs fused with the trunk along their length (arms hanging against
    the body). When > 0, this fixed radius (metres, for pixels in the points' units) is used; 0 (default)
    uses the relative radii of ``thin_part_radius_fraction``."""
    thin_part_radius_fraction: float = 0.6
    """... the largest thin-part radius as a fraction of the body's largest inscribed radius (the maximum of its
    distance transform: the trunk's half-thickness), so that it scales with the subject; 0 with
    ``thin_part_radius_m`` = 0 switches thin parts off."""
    thin_part_radius_fraction_min: float = 0.5
    """... the split is tried at fractions from this one up to ``thin_part_radius_fraction`` in steps of
    ``thin_part_radius_step``, smallest first, each on the nodes still free (a thin subject's arms are found
    at the smallest radius, a heavier one's at a larger; 0: the largest only)."""
    thin_part_radius_step: float = 0.05
    """... the step between those fractions."""
    thin_part_buffer_fraction: float = 0.57
    """... thin nodes within this fraction of the radius (as graph hops of one node spacing) of a segment are
    left out (the chains' stubs at the shoulder and hip); 0: ``thin_part_buffer_m`` instead."""
    thin_part_buffer_m: float = 0.04
    """... the buffer in metres when ``thin_part_buffer_fraction`` is 0."""
    thin_part_tube: float = 1.6
    """... a kept piece gives back (to the remainder) its voxels farther from its own 3-D skeleton curve than
    this multiple of their median distance (the trunk's edge and a thigh's top beside an arm; 0: off)."""
    thin_part_join_hops: int = 0
    """... before the size test, thin pieces of at least ``n0`` nodes are joined through the free nodes within
    this many graph hops of two of them (an arm whose thin part breaks at the elbow and where it presses
    into the trunk; random_subject(1) of ``arms_at_sides``: three pieces of 43-95 nodes per arm, each below
    segment size); 0 (default): off."""
    thin_part_fill_fraction: float = 0.7
    """... collinear thin pieces are joined into one tube and filled (an arm pressed into the trunk along its
    length, thin only in pieces): before the size test, the thin pieces of at least ``n0`` nodes that lie
    along one straight tube (``thin_part_fill_gap``, ``thin_part_fill_cos``, their union's linearity at least
    ``thin_part_linearity``) are joined, with the free nodes outside the buffer that lie near their common
    skeleton curve (``thin_part_fill_tube``) and are thin at this fraction of the body's largest inscribed
    radius (the trunk's ball, as ``extend_max_thin_fraction``: it covers the trunk beside the arm, not the
    arm's layer pressed into it); the result then faces F's size, linearity and spread tests as any piece.
    0: off. Default 0.7: random_subject(1)'s hanging arms (``arms_at_sides``, exact voxels at 2 cm; thin at
    0.55 of the inscribed radius in pieces of 95 + 93 nodes, below segment size, each) become one segment
    each, 0.97(227) with 220 of the arm's 396 voxels (off: no arm segment; 0.6: 0.95(189), 179 voxels;
    0.65: 0.98(196); 0.75: 0.99(205); 0.8: 0.96(239)); of the other 79 synth cases (20 poses x 4 subjects)
    only hand_on_knee (default subject) changes, arm 4 1.00(185) -> 0.96(285) (185 -> 274 of its 413
    voxels); the 24 open cases are identical; on the standard suite (86 carves) every segmentation is
    identical (the crease is filled; see ``thin_part_fill_max_added``) (docs/segment.md, F, "collinear
    pieces")."""
    thin_part_fill_gap: float = 2.0
    """... two pieces are grouped when their nearest voxels are at most this multiple of the thin-part radius
    apart (1.0-3.0: the same arms)."""
    thin_part_fill_cos: float = 0.9
    """... and when every piece's principal axis lies along the group's (|cos| >= this; the upper-arm piece:
    0.92, the hand's piece beside the thigh: 0.52; 0.8: the same arms, 0.95: no group)."""
    thin_part_fill_tube: float = 1.75
    """... the filled tube's radius: this multiple of the pieces' median distance to their common curve
    (1.5: arms 0.98(219); 2.0: 0.97(227))."""
    thin_part_fill_max_added: float = 0.7
    """... a group is filled only when the fill adds at most this multiple of the pieces' own nodes (a pressed
    limb is thin along most of its tube). Measured fills: arms_at_sides s1 0.44-0.49, hand_on_knee 0.08; on
    the standard suite's carves crouch s4 0.43, hands_clasped s1 0.18 (neither changes a result) and sit s1
    0.98 (pieces of 95 + 42 nodes filled with 134 of the crease-filled trunk side: an impure piece
    3:0.62(238), its registration no longer correct, label accuracy 0.739 -> 0.466)."""
    thin_part_fill_end_depth: float = 1.5
    """... a kept piece holding filled nodes gives back its end slabs (one node spacing of arc length along
    its curve) with no node at least this deep (node spacings; a strip of surface, not a tube: the hip's
    skin where the hanging arm's elbow passes inside the hip's outline). 0: no trim (arms 0.89(251), 27
    trunk voxels from the elbow down); 1.2: 0.93(242); 2.0: as 1.5."""
    thin_part_neck_conductance: float = 0.0
    """... a thin piece that fails the linearity or spread test is split at the best sweep cut of its own
    Fiedler vector when that cut's conductance (edges cut over the smaller side's degree sum) is at most
    this (two limbs joined through a neck of a few voxels: a hand on a thigh), and each side of segment
    size faces the tests on its own; 0 (default): off. At 0.001, exact voxels (2 cm, 80 synth cases): run
    for random_subject(1) gets its hanging arm, 4:0.95(489) with 466 of its 559 voxels (its piece at 0.5 of
    the inscribed radius, [16 trunk, 488 arm, 244 thigh], is cut through one edge at the hand: conductance
    0.0003; trunk 0.73 -> 0.79, still under the open test's 0.87: the thigh stays in it), and hand_on_knee
    (default subject) keeps the arm it has without the fill, 4:1.00(185) (0.0006); no other case changes
    (the next conductances are 0.0015-0.004: arms_crossed s1 / s3, stand s1, hand_on_knee s2, whose sides are
    impure arm pieces at 0.005). Standard suite, end to end: hand_on_knee s1 0.851 -> 0.894 (correct now;
    a pure arm piece 4:1.00(262)), hand_on_knee s4 0.813 -> 0.494 (a head + arm side, 0.62(149)); all 84.36 ->
    84.04 %, contact 81.14 -> 79.99 %: not neutral, hence off."""
    thin_part_regrow: bool = False
    """... a piece that fails the spread test (two limbs in contact) is segmented on its own eigenmap by
    spline growing, and its chains that pass the linearity and spread tests are kept (measured: changes
    one case of 80, bow for random_subject(3); off)."""
    thin_part_attach_cos: float = 0.9
    """... a kept piece that continues the attached end of a grown Type 1 chain is joined to it (the upper part
    of a limb whose chain, grown from its tip, stopped where the limb lies against the trunk): its axis is
    aligned with the chain's end direction, and so is the step from that end to the piece's nearest end,
    both with |cos| >= this (0: never joined) ..."""
    thin_part_attach_gap: float = 1.5
    """... and that step (between end-zone centroids) is at most this multiple of the (largest) thin-part
    radius."""
    thin_part_min_depth: float = 1.2
    """... a thin piece is kept only when the 90th percentile of its nodes' depth in the body (distance to the
    outside, node spacings; 1 at the surface) is at least this (a limb has an inside, a strip of surface
    does not)."""
    thin_part_linearity: float = 0.8
    """... a thin piece is kept when its 3-D points' first principal variance is at least this fraction."""
    thin_part_max_spread: float = 0.5
    """... and when its voxels' mean distance from its own 3-D skeleton curve is at most this fraction of
    the thin-part radius (one limb; a hand resting on a thigh makes a branched arm+thigh piece)."""
    merge_broken_chains: bool = True
    """Join two grown chains that meet end to end with no other segment at that joint (a limb whose growing
    stopped at a sharp bend, such as a running leg's knee; departure I)."""
    merge_end_fraction: float = 0.15
    """... a chain's end zone is this fraction of its nodes at each end (by site value)."""
    trim_splitting_chains: bool = True
    """Cut back a grown Type 1 chain that divides the nodes left after growing (the trunk) into two or more
    pieces larger than a segment (a heavy subject's leg chain grown on up the side of the trunk; departure K).
    On the standard suite's 80 clean cases 35 -> 42 register correctly and none gets worse; the quick suite's
    walk falls 0.789 -> 0.666 (its head chain is cut back right, but register does worse without it; see
    docs)."""
    trim_max_fraction: float = 0.6
    """... the cut is searched only among this fraction of the chain's nodes nearest its attached end."""
    trim_step_fraction: float = 0.05
    """... in steps of this fraction of its nodes, from the free end: the chain is cut at the first step in
    which at least ``trim_touch_fraction`` of its nodes have a grid neighbour left free (it runs along the
    trunk there; a limb touches the trunk at its attached cap only)."""
    trim_touch_fraction: float = 0.3
    """... that fraction (without such a step: nodes given back from the attached end until the chain
    touches one free piece)."""
    bend_chains: bool = True
    """Grow a Type 1 chain on past a bend (departure R, ``segment/_bend.py``): a chain whose growing stopped
    on the end error gets a fresh start at its growing end (the free grid neighbour of its end window nearest
    its spline's end point in eigenspace; its own N0 cluster, PCA and ``linearity_min`` test), grown by the same
    spline growing and end test; the continuation is appended when its spread is at most ``bend_max_spread``,
    it holds at least ``bend_min_fraction`` of the chain's nodes and it is no deeper than
    ``bend_max_depth_ratio`` allows. A sharply bent knee (run, ``random_subject(3)``) turns the leg's
    eigen-curve by 26 deg at the knee, faster than ``theta_max_deg`` lets the direction follow, and the thigh's
    norm (0.17-0.25 of the largest) is below ``start_norm_fraction``, so without it the thigh stays in the trunk
    (exact voxels, 2 cm: leg 320 -> 641 of 803 voxels, trunk 0.769 -> 0.841; the other 79 of 80 synth cases
    unchanged; standard suite: arms_crossed s3 0.745 -> 0.787, noisy walk s3 0.795 -> 0.833, no case worse)."""
    bend_min_fraction: float = 0.3
    """... a continuation smaller than this fraction of the chain it continues is not kept."""
    bend_max_depth_ratio: float = 1.2
    """... and a continuation whose median body depth exceeds this times that of the chain's attached half is
    not kept: the trunk beyond a limb's junction, not the limb's next segment beyond a bend."""
    bend_max_spread: float = 0.01
    """... and a continuation whose spread (as ``max_chain_spread``) exceeds this is not kept (the thigh of
    run s3: 0.0083; its short eigen-curve beside the trunk makes the ratio larger than along a whole limb)."""
    extend_chains: bool = True
    """Continue a grown Type 1 chain past its attached end along its own 3-D axis, through free nodes no
    thicker than its tube (a hanging arm whose chain, grown from the hand, stopped where the upper arm begins
    to lie against the trunk: walk, run; departure M). Layer by layer (grid hops) from the chain's attached end
    zone, a free neighbour of the front joins when it is thin at ``extend_thin_factor`` x the chain's end radius
    and lies within ``extend_tube_factor`` x that radius of the axis, which is re-estimated from the nodes
    nearest the front."""
    extend_radius_percentile: float = 90.0
    """... the chain's end radius: this percentile of its end zone's body depth (node spacings; the end zone is
    ``merge_end_fraction`` of its nodes at its attached end)."""
    extend_max_radius_fraction: float = 0.35
    """... only chains whose end radius is at most this fraction of the body's largest inscribed radius (the
    trunk's half-thickness) are continued: arms (0.27-0.33 of it in walk and run), not legs (0.4-0.6, whose
    continuation runs up an arm hanging against the thigh)."""
    extend_thin_factor: float = 2.0
    """... a candidate must be thin: not covered by any ball of this multiple of the end radius that fits
    inside the body (the trunk beside the arm is covered by larger balls)."""
    extend_max_thin_fraction: float = 0.7
    """... that ball's radius is at most this fraction of the body's largest inscribed radius (a leg is nearly
    as thick as the trunk: a larger ball fits nowhere, and everything would be thin)."""
    extend_thin_from_body: bool = True
    """... where a chain's continuation with that ball is shorter than ``extend_min_length``, it is retried
    with a ball of ``extend_max_thin_fraction`` x the body's largest inscribed radius (the trunk's size): an
    upper arm pressed into the trunk (walk, random_subject(1)) is covered by balls of 2 end radii that straddle
    arm and trunk (6-10 of its 22 tube nodes a layer are thin, so its continuation ends after 2.1 r and is
    given back: arm 1.00(233) of 518 voxels), not by the trunk's (arm 0.99(399), trunk 0.831 -> 0.856).
    Exact voxels, 80 synth cases: 5 change (walk s1, hand_on_knee s1, leg_raised s1, kneel s3, lean s3; arms
    0.97-0.99, more of each arm). Standard suite (with ``extend_retry_min_thin_fraction``): label accuracy
    83.69 -> 83.70 %, correct 63 % -> 63 %, joint median 28.1 -> 28.0 mm (stand s1 0.890 -> 0.896, 19.0 ->
    13.2 mm; stand s4 0.887 -> 0.880, 25.0 -> 29.5 mm). With the trunk's ball for every chain (not only as a
    retry): 83.5 %, 60 % (hands_clasped s1, kneel s4 lost).
    Departure M; docs/segment.md, "M: the pressed arm"."""
    extend_retry_min_thin_fraction: float = 0.45
    """... a retried continuation is kept only when at least this fraction of the tube's candidates in its
    layers are thin at the trunk's ball: a limb, pressed into the trunk or not, has most of its cross-section
    free of the trunk's balls (the retries kept on the 80 synth cases: walk s1 0.62, hand_on_knee s1 0.57,
    leg_raised s1 0.96, kneel s3 0.77, lean s3 1.00), a strip of the trunk's surface past the shoulder about a
    third (reach_up, default subject at 3 cm turned 35 deg: 0.35; kept, it took 34 trunk voxels into the arm,
    3:0.98(121) -> 0.82(155), tests/register/test_register_pipeline.py)."""
    extend_retry_longer: bool = False
    """... the retry with the trunk's ball is also made where the chain's own ball gave a continuation long
    enough to keep, and replaces it when it is a tube (``extend_retry_min_thin_fraction``) reaching at least
    ``extend_retry_min_gain`` end radii farther: an upper arm that presses into the trunk only after a few
    layers (walk, random_subject(3): the own ball's continuation stops after 4.6 r at a layer of 4 thin nodes
    of 9 in the tube, all arm; the trunk's ball follows it for 9.8 r). Exact voxels, 80 synth cases: 3
    change, every chain as pure or purer: walk s3 arms 3:1.00(196) 4:1.00(197) -> 3:1.00(256) 4:1.00(219)
    (with ``shoulder_trim``), trunk 0.875 -> 0.898; run s1 arm 3:1.00(396) -> 1.00(448), trunk 0.726 ->
    0.732; stand s3 arms 1.00(180) -> 1.00(259), trunk 0.898 -> 0.947. **Off by default**: on the standard
    suite (carves) it continues kneel s4's kneeling leg chain (314 -> 340 voxels, still pure) and register then
    loses that case (label accuracy 0.745 -> 0.628, joints 37 -> 173 mm; all 84.36 -> 84.23 %, correct 63 ->
    62 %, p90 117.4 -> 119.8 mm); no other case changes by more than a point. Departure M; docs/segment.md, M."""
    extend_retry_min_gain: float = 1.0
    """... the extra length (end radii along the axis) the trunk's-ball continuation must reach (walk s3: 9.8 r
    against 4.6 r and 6.8 against 5.4; run s1 5.1 against 3.7; the 24 open cases change alike from 0.5 to
    1.0; at 2 or 3 only walk s3's first arm)."""
    extend_type2_chains: bool = False
    """... Type 2 chains (grown from their middle both ways) are continued too, from either end (a hanging
    arm's chain grown from the elbow: run, random_subject(3), arm 4:1.00(195) of 332; a hand-on-hip arm's
    loop). Exact voxels, 80 synth cases: 3 change, each for the better: run s3 arm 1.00(195) -> 0.98(273),
    trunk 0.841 -> 0.861; hands_on_hips s1 arms 1.00(436) -> 1.00(487), trunk 0.861 -> 0.878; hands_on_hips
    s3 arms 1.00(218) -> 1.00(290), trunk 0.840 -> 0.877. Standard suite end to end (cached, 86 cases, with
    ``shoulder_trim``): label accuracy 84.36 -> 84.39 %, correct 63 -> 63 %, joint median 28.0 -> 27.8 mm, p90
    116.5 -> 115.7 mm; one case changes by more than a point, sit s1 0.739 -> 0.755 (joints 85.6 -> 70.7 mm).
    **Off by default**: the quick suite's sit s1 (another rig) then has a joint median of 63.4 mm, over its
    ceiling of 62.0 (53.7 recorded; tests/eigenbody/test_regression.py)."""
    extend_tube_factor: float = 1.2
    """... a candidate's largest distance from the axis, as a multiple of the end radius."""
    extend_min_layer_fraction: float = 0.35
    """... the extension stops at the first layer holding fewer nodes than this fraction of the median of its
    first three layers (the tube has ended; what is left is a strip of surface)."""
    extend_max_turn_deg: float = 30.0
    """... and where its axis has turned by more than this angle from the chain's end direction (a leg's
    extension turning up a hanging arm that touches the thigh)."""
    extend_min_length: float = 3.0
    """... an extension shorter than this many end radii along the axis is given back (a junction's stub,
    not a limb lying against the trunk)."""
    extend_max_length: float = 20.0
    """... at most this many end radii along the axis."""
    hand_free_end: bool = True
    """Re-type a thin grown Type 2 chain as Type 1 when one of its ends is a free end lying against another
    part (departure V, ``segment/_hand.py``): a hanging arm whose hand touches the thigh with its side is grown
    from its middle as a Type 2 chain (the contact closes a loop in the eigenmap), and its hand stays in the
    trunk (run, random_subject(3): arm 4:1.00(195) of 345). Each end of every grown Type 2 chain is continued
    as departure M continues a Type 1 chain's attached end; the chain is re-typed, its continuations kept, when
    past its thinner end's tip (along its axis) the body is empty and past the other's the body goes on
    (``hand_ahead_*``); otherwise it is left as it was. Runs after M, before ``shoulder_trim``; 3-D only.
    Exact voxels, 80 synth cases: 2 change: run s3 arm 4:1.00(195) Type 2 -> 4:0.98(273) Type 1, trunk 0.892
    -> 0.915 (its six-chain strict xfail passes; 20 / 19 / 14 / 13 -> 20 / 20 / 14 / 13 of the 24 open cases
    pass at trunk 0.87 / 0.90 / 0.93 / 0.95), and kneel s1's impure arm chains (0.79) change type only.
    Standard suite end to end (cached, 86 cases): every segmentation identical (11 carves have a Type 2
    chain, none is re-typed), all 84.36 % / 63 % / 28.0 mm. Departure V; docs/segment.md, V."""
    hand_ahead_radius: float = 0.5
    """... the cylinder past an end's tip has this radius, as a multiple of the end radius (the
    ``extend_radius_percentile`` of its end zone's body depth)."""
    hand_ahead_length: float = 3.0
    """... and this length, in end radii."""
    hand_ahead_max_open: float = 0.25
    """... the thinner end's cylinder is at most this share occupied (run s3's hand: 0.16; hands pressed into
    the hip: 0.88-1.00, hands_on_hips default, s2, s3 and their carves; hands_on_hips s1 0.40)."""
    hand_ahead_min_closed: float = 0.5
    """... and the other end's at least this share (run s3's shoulder end: 1.00; the carves of run s1 and sit
    s1, whose thin ends are open, 0.08 and 0.21: 0.00 there, so they are kept)."""
    shoulder_trim: bool = True
    """Give back the nodes of a thin grown Type 1 chain's attached end that lie outside its own tube (departure
    U, ``segment/_shoulder.py``): a raised arm's chain that ran on over the top of the shoulder (reach_up,
    random_subject(2): 17 trunk voxels in each arm chain, 0.946). The tube is measured on the chain a few
    radii behind its end zone (``shoulder_trim_ref_near`` to ``shoulder_trim_ref_far`` end radii from the end
    zone's centroid, towards the free end: its principal axis and its nodes' largest distance from it, ``R``);
    the nodes nearer the end than that stretch and more than ``R + shoulder_trim_margin`` from the axis are
    made free (with what that cuts off from the chain), for the remainder. Runs after M, before the thin-part
    split; 3-D only. Exact voxels, 80 synth cases: 14 change by 1-14 nodes a chain, no limb less pure:
    reach_up s2 arms 0.946(316) -> 0.968(309) (its strict xfail passes), run s2 arm 0.899 -> 0.922,
    hand_on_knee s2 0.919 -> 0.944, kneel s2 0.927 -> 0.936, kneel s3 0.970 -> 0.988, hand_on_knee s3 0.984
    -> 0.996, walk 0.985 -> 0.995, stand 0.974 -> 0.977, sit s3's legs 0.993 -> 1.000; own arm voxels given
    back in hand_on_head s3 and wave s3 (8 each; trunk 0.886 -> 0.884, 0.959 -> 0.956), stand s3 (2 each).
    Standard suite end to end (cached, 86 cases): label accuracy 84.36 -> 84.36 %, correct 63 -> 63 %, joint
    median 27.9 -> 28.0 mm, p90 117.4 -> 116.5 mm; no case changes by more than a point. The subject-2 arms of
    t_pose and a_pose run on along the clavicle inside the tube: not given back."""
    shoulder_trim_max_radius_fraction: float = 0.45
    """... only chains whose end radius (``extend_radius_percentile`` of the end zone's body depth) is at most
    this fraction of the body's largest inscribed radius: arms (random_subject(2)'s: 0.40; M's 0.35 leaves
    them out) and necks, not legs (0.5-0.6)."""
    shoulder_trim_ref_near: float = 2.0
    """... the tube is measured on the chain's nodes between this many and ``shoulder_trim_ref_far`` end radii
    from the end zone's centroid; the nodes nearer than this (and past that stretch along the axis) may be
    given back."""
    shoulder_trim_ref_far: float = 6.0
    """... (end radii; about the upper arm)."""
    shoulder_trim_margin: float = 1.0
    """... a node is outside the tube when it lies more than this many node spacings beyond ``R`` (at 0.5 the
    24 open cases gave back 1-45 own nodes from 30 chains, arms, heads and legs (measured with the stretch
    chosen by distance alone); at 1.0 only reach_up s2's 7 + 7 trunk nodes, run s2's 8 trunk nodes and walk's
    4, half of them trunk)."""
    shoulder_trim_max_tube_ratio: float = 1.2
    """... and only where that stretch is a straight tube: ``R`` at most this multiple of the end radius (a
    bent arm's elbow in the stretch widens it: run 3.47 / 2.0; kept: 0.92-1.1, reach_up s2 2.21 / 2.0)."""
    continued_trim: bool = True
    """Run U's tube test again, with ``continued_trim_margin``, on the chains departure M continued (departure
    X, ``segment/_continued_trim.py``): M's tube, around an axis it re-estimates layer by layer, takes the
    shoulder's voxels beside a swinging upper arm (run, random_subject(2): arm 4:0.922(320), 25 trunk voxels;
    U's margin of one spacing keeps them). Exact voxels, 80 synth cases (24 open + 56 others): 21 change, by
    2-26 nodes a chain; no limb less pure by more than 0.001 (hands_clasped default arm 0.908 -> 0.907);
    limbs above 0.95 now: run s2 0.922 -> 0.958 (its strict xfail passes), hand_on_knee default leg 0.939 ->
    0.972, hand_on_knee s2 arm 0.944 -> 0.982, kneel s2 arms 0.936 -> 0.960, hand_on_head s2 and wave s2 arm
    0.948 -> 0.960. The cost is own voxels given back to the trunk: walk default arms 380/395 -> 370/378
    (trunk 0.930 -> 0.924), sit s1 legs 978 -> 952 (trunk 0.785 -> 0.778), kneel s3 arms 260 -> 242 (trunk
    0.943 -> 0.933), stand s3 arms 178 -> 167 (trunk 0.901 -> 0.895). Standard suite end to end (cached, 86
    cases): label accuracy 85.17 -> 85.18 %, correct 78 -> 78 %, joint median 28.0 -> 28.0 mm, no case
    changes by more than a point (on a carve the crease beside the arm is filled and M rarely continues)."""
    continued_trim_margin: float = 0.0
    """... a continued chain's end node is outside its tube when it lies more than this many node spacings
    beyond the tube's largest radius ``R`` (U's ``shoulder_trim_margin`` is 1.0; at 0.5 run s2's arm is only
    0.931)."""
    bent_tube: bool = False
    """Off: it costs the standard suite end to end (below). Continue each grown chain's attached end that M did not continue along the next limb segment's own
    3-D tube past a bend (departure Y, ``segment/_bent_tube.py``): a leg chain stopped at a bent knee (run
    s1's shank, 579 of 1405 leg voxels; crouch, hand_on_knee) leaves the thigh in the trunk, R's fresh start
    in eigenspace stops after one window and M follows only the chain's own axis. The free nodes within
    ``bent_tube_ball`` end radii of the end zone give the next segment's axis (principal) and radius ``rt``
    (90th percentile of their body depth); M's layers (thin at ``extend_thin_factor`` x ``rt``, within
    ``bent_tube_factor`` x ``rt`` of the axis, M's stops) are appended when they reach
    ``extend_min_length`` x ``rt``. Runs after the thin-part split, before the remainder. Exact voxels, 80
    synth cases: 4 change, legs only, all better: run s1 leg 6 579 -> 1424 voxels (0.960; trunk 0.727 ->
    0.849, still 5 chains: with ``thin_part_neck_conductance`` 0.001 as well six pure chains, trunk 0.932),
    crouch s1 legs 478 -> 751 (trunk 0.651 -> 0.706), hand_on_knee s2 legs 281/724 -> 625/833 (0.682 ->
    0.776), hand_on_knee s3 289/680 -> 716/787 (0.768 -> 0.893). Standard suite end to end (cached, 86
    cases): label accuracy 85.18 -> 84.49 %, correct 78 -> 74 %: on carves it continues an arm into the
    trunk (noisy walk s3, 240 trunk voxels, -15 points), a leg into the other leg (sit s1, -6), a head into
    the arm (hands_on_hips s3), and even pure thigh continuations cost register (hand_on_knee s2: 319 leg
    voxels added, 0.729 -> 0.569, no longer correct; run s4 -7). Figures: docs/segment.md, departure Y."""
    bent_tube_ball: float = 3.0
    """... the next segment's axis and radius come from the free nodes within this many end radii of the
    end zone's centroid (a knee: 188 thigh nodes at run s1)."""
    bent_tube_max_radius_ratio: float = 1.2
    """... only where that radius is at most this multiple of the chain's end radius (a thigh past a knee:
    1.04-1.12; a head past the neck into the trunk 1.41-1.61, an arm's shoulder end 1.26-1.41)."""
    bent_tube_factor: float = 1.5
    """... nodes within this many ``rt`` of the axis are the tube (M's ``extend_tube_factor`` is 1.2: run
    s1's thigh then gives 435 of 826 voxels, at 1.5 641)."""
    bent_tube_min_length: float = 3.0
    """... and only when the continuation reaches this many ``rt`` (M's ``extend_min_length`` is 3.0, the
    value Y was measured with). At 67ab7e1, 1 cm off the lattice, Y's continuations of heads past the neck
    into the shoulders are 3.2 rt long (run s3 +58 nodes, head 0.91; reach_up s3 +78, 0.82) against 3.6-5.3 rt
    for thighs past a knee (run s1 / s3, crouch s1, hand_on_knee s2 / s3): at 3.5 the heads are left alone and
    ``shift.py`` at (1, 1, 1) cm passes 20/19/16 -> 21/20/15 at trunk 0.87/0.90/0.95 with Y (3.0: 19/18/14);
    the raised arm of reach_up s2 (4.6 rt, arm 0.65) still runs on. Y itself stays off (end to end, see
    /work/notes/knee_doc.md), so this is its field only."""
    bent_tube_max_gain: float = 0.0
    """... and only when it adds at most this many times the chain's own node count (0, default: no limit,
    as Y was measured). A thigh past a knee adds 0.9-1.3 x its shank (run s1 570 -> +620, run s3 312 -> +359,
    carve run s4 385 -> +447); on the coarse noisy walk s3 carve Y runs a 90-node arm chain +283 / +317 nodes
    into the trunk (label accuracy 0.865 -> 0.392 / 0.713 at carve margins 0.05 / 0.065)."""
    # --- run-on cut (``segment/_run_on.py``) -------------------------------------
    runon_cut: bool = True
    """Cut back a grown Type 1 chain where it ran on into a thicker part: off a lattice aligned with the body
    a leg's eigen-curve runs on smoothly past the crotch up the pelvis (T pose, default subject, body shifted
    1 cm: leg 0.59(2070)). Per equal-count bin of the chain (``runon_step_fraction``), the body's cross-section
    normal to the chain's local axis (the slab piece connected to the bin) against the largest cross-section
    of the chain's own nodes over its free half; cut at the first bin of the attached ``runon_max_fraction``
    from which on ``runon_thick_fraction`` of the bins are thicker by ``runon_area_ratio`` and hold at least
    ``runon_min_cover`` of that section, when they are ``runon_min_fraction`` of the chain. Runs after K;
    3-D only. Off: 24 open cases passing at trunk 0.87 / 0.90 / 0.95 (``shift.py``), aligned 2 cm 20 / 20 / 13
    -> 20 / 20 / 12; body shifted (1, 1, 1) cm 12 / 12 / 11 -> 17 / 14 / 10; held-out lattices 17 -> 17,
    11 -> 13, 16 -> 19 (heading 20), 15 -> 16 (2.5 cm), 9 -> 14 (1.44 cm) at 0.87. Standard suite end to end
    85.17 / 78 / 28.0 / 116.5 -> 85.22 / 78 / 27.2 / 113.3, but nine cases lose 1.0-1.8 points of label
    accuracy (legs cut at the crotch + 1 radius; register gives the thigh's top to the trunk). Off by default:
    at the standard suite's three other carve grid phases (``carve.margin_m`` 0.055 / 0.06 / 0.065, with X and
    AA on) it costs 0.42 / 0.03 / 0.75 points of label accuracy and 2 / 0 / 1 registrations (mean over the four
    phases 84.01 -> 83.72 %, 74.7 -> 73.8 % correct; mean joint median 28.2 -> 27.9 mm), and on the held-out suite
    84.77 / 77 -> 84.50 / 75 (t_pose s7 no longer correct): off at 4236aca. **On again in session 9**, with the
    cut across the limb's axis (``runon_axis_bins``, ``runon_tube_radii``, ``runon_keep_radii`` 1.5), the kept
    piece the chain's majority, and the two gates (``runon_min_rise``: only chains along the vertical;
    ``runon_min_free_contact``: the given-back nodes border free nodes): Z off -> on, standard suite at the four
    grid phases 85.24 / 83.18 / 84.68 / 82.94 -> 85.42 / 83.26 / 84.74 / 82.92 % (mean 84.01 -> 84.09 %,
    registrations 74.7 -> 74.7 %), held out 84.76 / 76.7 -> 84.75 / 76.7 (a tie: a_pose s7 0.916 -> 0.891, still
    correct, against leg_raised s5 and others up); on exact voxels the six lattices off the aligned one pass 90 ->
    101 of 144 at trunk 0.87 (aligned 21 / 21 / 20 / 15 -> 21 / 21 / 19 / 15): on."""
    runon_step_fraction: float = 0.05
    """... bins of this fraction of the chain's nodes."""
    runon_slab_half: float = 1.0
    """... the cross-section is the body's slab within this many node spacings of the bin's normal plane."""
    runon_area_ratio: float = 2.5
    """... a bin is in a thicker part when the body's cross-section exceeds this multiple of the limb's own
    (legs: thigh 1.6-1.8 x the free half's largest on aligned grids, crotch 2.4-3, pelvis 3.5-4.5)."""
    runon_min_cover: float = 0.2
    """... and the chain holds at least this share of it (run into the part, not lying beside it: walk's
    pressed arms hold 0.0-0.1 of the trunk's section, a leg run on into the pelvis 0.3-1.0)."""
    runon_max_cover: float = 0.8
    """... and at most this share (the section holds another part; a section the chain fills alone is its own
    bend cut obliquely: run s1's elbow, 3.7 x the forearm's, cover 1.0; legs entering the pelvis 0.3-0.6)."""
    runon_stay_ratio: float = 2.0
    """... from the first such bin on, a bin stays in it while the body's section exceeds this multiple of the
    limb's (with no share asked: the chain may have taken the whole part, as a_pose's leg at heading 20 deg)."""
    runon_thick_fraction: float = 0.8
    """... at least this share of the bins from the cut to the attached end stay in it."""
    runon_min_fraction: float = 0.2
    """... and they hold at least this share of the chain (a leg stopped at the crotch has 2-3 thick bins of
    20, the slab there holding both thighs)."""
    runon_keep_radii: float = 1.5
    """... the chain keeps its nodes up to this many limb radii (the own section's, just before the widening)
    past the plane where the body widens (a leg goes on past the crotch to the hip joint). 1.5 with the cut
    across the limb's axis (runon_axis_bins): standard suite with Z on, mean over four carve grid phases
    84.04 % / 74.4 % correct, against 83.6 % / 72 % at 1.0 (phase 0.065: 82.2 %); 2.0 costs on exact voxels
    (shifted T pose leg 0.982 -> 0.965)."""
    runon_axis_bins: int = 3
    """... the cut's plane lies across the limb's own axis, taken through the centroids of this many bins before
    the widening (3 of 20: the thigh's top 15 %), not across the chain's direction at the widening, which points
    where the chain ran on (into the pelvis): a plane across it kept one side of the thigh's top, and the cut
    leg's curve end lay 15-49 mm off the true hip-knee line on carves (t_pose s2 24 mm, walk s1 49 mm), which
    moved register's hip estimate (t_pose s2 19.5 -> 32.3 mm) and its junction tube off the thigh."""
    runon_tube_radii: float = 1.5
    """... past that plane the chain keeps only its nodes within this many limb radii of that axis (without it
    a trunk bent forward given back with the leg's cut, bow s1, loses Z's 18-point gain)."""
    runon_min_bin_layers: float = 1.0
    """... a chain is measured only when its bins hold at least this many layers of the limb's own largest
    section (nodes a bin over that section's area): shorter bins are the grid's noise (small or coarse bodies:
    the standard suite's sit s3 carve, legs of 90 nodes, lost its registration without it)."""
    runon_max_fraction: float = 0.6
    """... the cut is searched in the attached part of the chain, this share of its nodes (a foot's section is
    large at the free end)."""
    runon_min_free_contact: float = 0.5
    """... and only when at least this share of the given-back nodes' neighbours outside the chain are free
    (the remainder that takes them). Where they border another grown chain that ran on through the trunk
    itself (standard suite, reach_up s2 at carve grid phase 0.065: 0.0), the given-back nodes became a 263-node
    segment of their own that register joined to the cut leg, and the other chain was taken for the trunk
    (0.863 correct -> 0.741 wrong); every other cut of the standard and held-out suites has 1.0, but a_pose s1
    at phase 0.065 (0.0, 35 nodes; 0.954 -> 0.950)."""
    runon_min_rise: float = 0.25
    """... and only when the limb lies along the body's vertical: the z component (+z is up,
    docs/conventions.md) of the unit vector from the free end's bin centroid to the last bin before the
    widening is at least this in magnitude (either sign: a leg run on up into the pelvis +0.39 (kneel s3) to +1.0, a head run
    on down into a trunk bowed forward, bow s1 -0.43, walk s1 -1.0). Horizontal arms running into the shoulders
    are left alone (held-out t_pose s7 -0.01/-0.02/-0.01: 0.706 wrong -> 0.771 correct; hands_clasped s1
    -0.10/-0.14). Standard suite, both gates, Z on against Z off, mean over four carve grid phases 84.09 / 74.7
    against 84.01 / 74.7 (without the gates 84.04 / 74.4); held out 84.75 / 76.7 against 84.76 / 76.7 (without
    84.62 / 75.0)."""
    runon_tube_tilt: float = 1.0
    """... where the limb runs up at a slant (a spread leg), the kept tube's radius (``runon_tube_radii``) is
    divided by the z component of the limb's axis to this power (at most ``runon_tube_tilt_max`` times); 0: off.
    A spread leg meets the pelvis obliquely and its top beside it lies farther off its axis: held-out a_pose s7
    (axis z 0.68 / 0.59, both legs cut) 0.891 -> 0.915 strict label accuracy at 1.0 (Z off 0.916; joint median
    66.7 -> 18.5 mm); held out 84.75 -> 84.79 %, standard suite at the four carve grid phases 85.42 / 83.26 /
    84.74 / 82.92 -> 85.43 / 83.26 / 84.75 / 82.93 % (registrations equal; no other case > 1 point). On since
    O's end gate reads the 75th percentile (``fork_end_percentile``): with the 90th, on exact voxels shifted (1, 1,
    1) cm subject 2's a_pose and reach_up legs (axis z 0.965) keep 7 more nodes, that gate reads 0.66 -> 0.86 >
    0.85 and O is skipped (trunk 0.946 / 0.945 -> 0.908 / 0.902; ``bench_segment.py --lattices`` 18 / 18 / 17 /
    13 -> 18 / 18 / 15 / 13 there); the 75th reads 0.51 -> 0.55 < 0.65 and O continues them (trunk 0.954 /
    0.950; 18 / 18 / 18 / 15). ``runon_tube_tilt`` 2 / 3 moved the same two cases either way under the 90th."""
    runon_tube_tilt_max: float = 1.5
    """... the tilt widens the kept tube by at most this factor."""
    # --- a leg cut back at the crotch beside its partner keeps its nodes (segment/_crotch.py, departure AB) ---
    crotch_keep: bool = False
    """Undo departure Z's cut of a chain whose wide bins past the cut are shared with another grown chain (the
    other leg: past the crotch the slab holds both thighs), when that chain was cut too and is not running on
    alone into the pelvis (a mutual crotch; segment/_crotch.py, departure AB). Why: on the narrow-hipped
    subject 2, Z cuts legs that hold no trunk voxel (body shifted (1, 1, 1) cm: 86-141 nodes a leg, 96-100 %
    leg), and neither O nor S takes them back (off the lattice the body's depth there exceeds the thigh's
    tube by 0.75-1.5 node spacings, as the pelvis's does; O's end gate reads 0.94 > fork_max_end_excess).
    Off by default: on the development lattices (aligned, (1, 1, 1) cm) the 24 open cases pass the six-chain
    test at trunk 0.87 / 0.90 / 0.93 / 0.95 21 / 20 / 18 / 14 -> 21 / 20 / 18 / 15 and 18 / 15 / 14 / 10 ->
    18 / 17 / 16 / 12 (t_pose, a_pose, reach_up s2 trunk 0.87-0.88 -> 0.93-0.96), but both of those lattices
    are mirror-symmetric (the legs are cut alike); held out, it undoes real run-ons (walk at (1.7, 0.4, 1.1)
    cm leg 1.00 -> 0.87, reach_up s2 at 1.44 cm leg 1.00 -> 0.83; at 2.5 cm restored legs are continued by O
    into the pelvis, reach_up 0.99 -> 0.93): 13 -> 12, 15 -> 14, 15 -> 14 passing at 0.87 there."""
    crotch_min_share: float = 0.2
    """... a wide bin is shared when other grown chains' nodes are at least this share of its slab piece
    (crotch bins of a leg beside its partner: 0.33-0.49; a leg alone in the pelvis: 0.00-0.02)."""
    crotch_shared_bins: float = 0.75
    """... the chain's cut is undone when at least this share of its wide bins past the cut are shared, and
    each chain it shares them with was cut by Z and passes this test too (a mutual crotch)."""
    # --- a head run on past its neck into the shoulders, cut back (segment/_neck.py, departure AC) ---
    neck_cut: bool = True
    """Cut a head chain that ran on past its neck into the shoulders (segment/_neck.py, departure AC): past
    the narrowest bin (Z's bins and sections) of its attached half, at most ``neck_max_ratio`` of the largest
    section of its free half, the first bin wider than ``neck_widen`` x the neck that the chain holds
    ``neck_min_cover`` to ``neck_max_cover`` of and after which every bin to the end is as wide
    (``neck_min_bins`` at least) goes to the trunk with the rest of the attached end. Runs on the finished
    chains before S, so Segmentation.core (register's input) does not see it: standard suite end to end
    identical. Body shifted (1, 1, 1) cm: walk s2 head 0.94 -> 0.99, walk s3 0.88 -> 1.00, the 24 open cases
    passing the six-chain test at trunk 0.87 / 0.90 / 0.93 / 0.95 18 / 15 / 14 / 10 -> 19 / 16 / 15 / 10;
    aligned unchanged (no head cut: a head stopping at the shoulders has one wide bin, its last, all head);
    held-out lattices (0.5, 1.3, 0.7) and (1.7, 0.4, 1.1) cm, 1.44 and 2.5 cm: the same counts (2.5 cm: walk and
    walk s3 heads 0.96 / 0.93 -> 1.00, those cases failing on other parts), heading 20 deg 18 -> 19 at 0.87."""
    neck_max_ratio: float = 0.6
    """... a chain has a neck when the narrowest section of its attached half is at most this share of the
    largest on its free half (heads 0.3-0.5)."""
    neck_widen: float = 2.25
    """... the shoulders begin at the first bin past the neck whose section exceeds this multiple of the
    neck's."""
    neck_min_cover: float = 0.2
    """... of which the chain holds at least this share (a pressed or crossing arm's slab holds the trunk:
    the arm's share 0.04-0.11) ..."""
    neck_max_cover: float = 0.8
    """... and at most this share (a head's own bins: 1.0) ..."""
    neck_min_bins: int = 2
    """... and after which the bins stay that wide to the chain's end, this many bins at least (a head that
    stops at the shoulders' top has one such bin, its last: 2.6-5.1 x the neck, all head)."""
    # --- the pressed upper arm given back to its chain (segment/_upperarm.py) ---
    upper_arm_claim: bool = True
    """Give the trunk's voxels of an upper arm pressed against the trunk (walk, run: the arm chain holds the
    arm's outer side, a rind along the seam stays in the trunk) back to the arm's chain: the arm's tube, of
    the radius measured on the chain's free stretch and the axis fitted to the free surface of its attached
    half, claims the trunk's nodes inside it where the body is no deeper than the tube explains
    (``upper_arm_*``; ``segment/_upperarm.py``). Runs after ``junction_solids`` on the finished chains, so
    ``Segmentation.core`` (what register fits) does not see it. 3-D only. Exact voxels, 2 cm, 80 synth cases
    (20 poses x default, 1, 2, 3): 34 change, every trunk chain purer (walk 0.930 -> 0.950, walk s1 0.913 ->
    0.946, s2 0.910 -> 0.943, s3 0.904 -> 0.967, run 0.922 -> 0.955, stand s1 0.933 -> 0.959, kneel s2 0.940 ->
    0.984); the 53 arm chains that change gain 3306 arm voxels and 87 others, none falls below 0.95 that was
    above (lowest: walk s3 1.000 -> 0.962, run 1.000 -> 0.969, hand_on_knee 0.961 -> 0.953). The 24 open cases
    pass the six-chain test at trunk 0.87 / 0.90 / 0.93 / 0.95: 20 / 20 / 14 / 13 -> 20 / 20 / 18 / 15 (run and
    walk s3 reach 0.95). Standard suite end to end: identical (register reads the core). Cost 2-33 ms a body."""
    upper_arm_min_contact: float = 0.3
    """... only a chain whose attached half (ranks 0.5-0.9 from its free end) has at least this fraction of its
    nodes touching the trunk (pressed along its length; a raised arm meets the trunk at its end only). Walk's
    pressed arms: 0.33-0.71 (walk s3 0.33 / 0.37, left out at 0.4); legs 0.03-0.13, heads 0."""
    upper_arm_max_free_contact: float = 0.5
    """... and whose free stretch (ranks 0.25-0.5, where the arm's radius is measured) has at most this fraction
    of its nodes touching the trunk (an arm pressed along its whole length, arms_at_sides, has no free stretch
    to measure its radius on: 0.65-0.92 there, the arms then took trunk and thigh voxels, 0.98 -> 0.91)."""
    upper_arm_max_radius_fraction: float = 0.45
    """... only a chain whose free-stretch radius is at most this fraction of the body's largest inscribed
    radius (exact voxels: arms 0.34-0.45, legs 0.45-0.46; on carves arms 0.36-0.41, legs 0.41-0.44: the legs are
    told apart by being a fork's two chains, departure O, which are skipped)."""
    upper_arm_max_tilt_deg: float = 15.0
    """... and only where the fitted axis lies within this angle of the attached half's principal axis (and
    within one radius of its centroid)."""
    upper_arm_margin: float = 0.5
    """... a trunk node is in the tube when it lies less than the radius plus this many node spacings from the
    fitted axis ..."""
    upper_arm_reach: float = 6.0
    """... between the attached half's median site and this many node spacings past the chain's end (one pass:
    at 1.0 walk s3's trunk 0.913, run's 0.934; at 6.0 0.927 and 0.948, run's arm 1.00 -> 0.98: past the end the
    tube is extrapolated and takes the shoulder's top, 8 trunk voxels there) ..."""
    upper_arm_tol: float = 1.2
    """... and the body's depth there less the tube's (radius - distance from the axis), averaged over the node
    and its grid neighbours, is at most this many node spacings (the arm's rind along the seam lies 0.6-2.0
    spacings deeper than its tube, the trunk's voxels in the tube as much: at 1.3 crouch s1's arms 0.955 ->
    0.943, sit s2's 0.994 -> 0.985, walk 0.950 -> 0.951; at 1.6 walk s1's and s3's arms 0.94)."""
    upper_arm_passes: int = 3
    """... the claim is made this many times, each pass refitting the arm's tube (its axis on the attached
    half's free surface) on the chain with what the passes before claimed; it stops early when a pass takes
    nothing. Trunk purity at 1 / 2 / 3 passes: walk 0.949 / 0.950 / 0.950, walk s1 0.938 / 0.946 / 0.946, s3
    0.927 / 0.952 / 0.967 (its arm 0.973 / 0.955 / 0.962), run 0.948 / 0.955 / 0.955; 5 passes change only walk
    s3 (0.969) and crouch s1 (arms still growing, 0.95-0.96)."""
    upper_arm_hanging: bool = True
    """... also for a chain below ``upper_arm_min_contact`` whose arm hangs beside the trunk rather than pointing
    into it (the cosine between its fitted axis, towards its attached end, and the direction from that end to
    the trunk's centroid at most ``upper_arm_hanging_max_cos``), with the tube reaching
    ``upper_arm_hanging_reach`` past the chain's end, in one pass: a swinging arm whose chain stopped before
    the upper arm meets the trunk (run, subjects 1-3: the chain holds the forearm, 200-380 of 350-550 arm
    voxels; contact 0.03), and an A pose's arm chain that stopped short of the shoulder off the aligned
    lattice (a_pose s1 at (1, 1, 1) cm: 475 of 578). Exact voxels, 2 cm, the hanging chains' claims (one
    pass, reach 6): run arms 52-92 arm voxels of 63-94 claimed, a_pose s1 shifted 67 of 80; with no gate the
    raised arms of T, star and reach up, whose axis points into the trunk (cosine 0.45-0.99), took the
    shoulder (t_pose s2 0 arm voxels of 52, star 0 of 40, t_pose default aligned 4 of 80); the hanging ones
    measure -0.40-+0.07. ``Segmentation.core`` does not see it: end to end identical (standard suite, four grid
    phases, 84.0 % / 75 %; held out 84.8 % / 77 %). Only Type 1 chains, and only past the chain's end layer.
    The 24 open cases (``bench_segment.py --lattices``) passing the six-chain test at
    trunk 0.87 / 0.90 / 0.93 / 0.95: aligned 21 / 21 / 18 / 15 -> 21 / 21 / 20 / 15; the six other lattices
    80 / 76 / 66 / 45 -> 80 / 76 / 67 / 48 of 144, no lattice losing a case (a_pose s1 at (1, 1, 1) cm passes:
    trunk 0.940 -> 0.966, arms 1.000(475) -> 0.977(555)); arms it makes less pure: walk s1 / s3 on three
    lattices (1.00 -> 0.89-0.96, cases failing on other parts) and of the 56 other synth poses (7 change, each
    voxel-purer overall: stand 0.937 -> 0.960, bow s2 0.848 -> 0.873) stand s3 and lean s2 (0.93-0.94).
    Departure AD, docs/segment.md."""
    upper_arm_hanging_max_cos: float = 0.2
    """... that cosine's largest value (hanging chains -0.40-+0.07, raised arms pointing into the trunk +0.45
    and up)."""
    upper_arm_hanging_reach: float = 6.0
    """... and that reach past the chain's end (node spacings; as ``upper_arm_reach``)."""
    upper_arm_hanging_min_length: float = 2.5
    """... a hanging chain's claim is kept only when it holds at least this length of the arm's tube (claimed
    nodes over pi R^2, node spacings): the rest of an arm, not a sliver of the shoulder past a chain that had
    reached its joint. Exact voxels, 2 cm: kept claims 4.0-6.4 (a_pose s1 shifted, run arms), given back 0.4-1.6
    (the aligned A poses: 7-37 nodes, 0-22 of them arm; a_pose shifted (0.5, 1.3, 0.7) cm: 7 nodes, its arm
    0.962 -> 0.948 without this gate)."""
    upper_arm_refit: bool = True
    """After AA's passes, the tube of each pressed chain that gained is fitted once more on the chain as grown
    and what the passes claimed outside it (or cut off by what it gives back from the chain as it was) goes
    back to the trunk. The first pass fits the axis on the pressed half's free surface alone, and off the
    aligned lattice it can be 11 deg off the arm: walk s1 and s3 at (1, 1, 1) cm put the shoulder joint 3.8 /
    2.9 spacings from that axis (1.0 / 0.7 from the refitted one), and what the first tube took past the
    chain's end and along the seam (30 / 17 trunk voxels) the later, better passes kept. Exact voxels, the 80
    synth cases aligned and the 24 open cases on six other lattices (224 bodies): 44 change, no arm chain less
    pure by more than 0.001, trunks -0.0 to -0.3 points; walk s1 / s3 at (1, 1, 1) cm arm 3 0.939 -> 0.998 /
    0.948 -> 0.990, walk s1 at (0.5, 1.3, 0.7) cm 0.857 -> 0.922, walk s3 turned 20 deg 0.945 -> 0.988, walk at
    2.5 cm 0.936 -> 0.977, aligned walk s3 0.962 -> 1.000. ``python benchmarks/bench_segment.py --lattices``:
    six off-lattice lattices 101 -> 105 of 144 at trunk 0.87, aligned unchanged. A post-pass:
    ``Segmentation.core`` does not see it."""
    upper_arm_keep_pressed: bool = True
    """A chain one of AA's passes claimed for as pressed stays an arm in the later passes: its contact and
    radius gates are not asked again and its orientation is kept. The later passes refit the tube on the
    grown chain, whose free stretch (ranks 0.25-0.5 from the free end) moves up the arm as the chain grows at
    its attached end and measures it thicker (walk s3 at (1, 1, 1) cm: R 2.17 -> 2.31, over 0.45 of the
    body's inscribed radius: "thick" from the second pass on, and the 46 arm voxels the refitted tube holds
    stay in the trunk). With ``upper_arm_refit`` on, exact voxels, the 224 bodies of AE (80 synth cases
    aligned, the 24 open cases on six other lattices): 20 change, every trunk but one purer (walk s3 at
    (1, 1, 1) cm 0.948 -> 0.969, 1.44 cm walk s2 0.759 -> 0.777 (leg 6 takes its thigh's top back, 1081 -> 1294
    at 1.000), bow s3 0.858 -> 0.867, sit 0.755 -> 0.763; walk s2 at (1.7, 0.4, 1.1) cm 0.930 -> 0.929) and arm
    chains that grow by 1-50 nodes at -1.8 to +0.7 points, none below 0.95 (turned 20 deg run arm 4 0.986 ->
    0.968, walk s3 at (1, 1, 1) cm arm 3 0.990 -> 0.976, walk s2 at (1.7, 0.4, 1.1) cm 0.988 -> 0.979, 2.5 cm
    run 0.958 -> 0.950). ``bench_segment.py --lattices``: (1, 1, 1) cm 20 / 19 / 17 / 13 -> 20 / 19 / 18 / 14
    at trunk 0.87 / 0.90 / 0.93 / 0.95, the other lattices unchanged. A post-pass: end to end identical."""
    fork_chains: bool = True
    """Continue the two chains of a fork (two grown Type 1 chains of one thickness whose attached ends lie
    side by side: the legs) past the crotch, where their growing stopped, through the free and trunk nodes
    their own tube explains: the top of each thigh beside the pelvis, up to the hip joint (departure O,
    ``segment/_fork.py``). It runs on the finished chains, before ``junction_solids``; the chains as grown
    are kept in ``Segmentation.core``. The tube's axis and radius come from the chain's attached half; a
    node joins when the body there is no deeper than the tube allows (deeper: the pelvis). On by default
    since register reads ``Segmentation.core`` (T): exact voxels, the 24 open cases at 2 cm, trunk purity
    min / mean 0.726 / 0.905 -> 0.726 / 0.932, limbs >= 0.95 where they were; end to end (standard suite)
    identical, since register fits on the chains as grown. Before T, register fitted the longer leg chains
    and the joint median rose 27.9 -> 29.7 mm (knees, ankles: docs/register.md, "O and S end to end")."""
    fork_axis_fraction: float = 0.5
    """... the tube's axis and radius are fitted to this fraction of the chain's nodes at its attached end."""
    fork_max_radius_ratio: float = 1.15
    """... two chains form a fork only when their tube radii differ by at most this ratio (legs 1.00-1.07; a
    head's tube is 1.18-1.43 times an arm's)."""
    fork_max_gap: float = 2.5
    """... and their attached end points lie within this multiple of the two radii summed (legs 1.1-1.7; the
    arms are a shoulder width apart, 3-5)."""
    fork_min_cos: float = 0.1
    """... and their axes point the same way: cosine at least this."""
    fork_cap_length: float = 0.5
    """... the tube runs on this many radii past the chain's end, then closes with a hemisphere."""
    fork_max_excess: float = 0.75
    """... a free node joins when its body depth exceeds the tube's depth there by at most this many node
    spacings."""
    fork_max_end_excess: float = 0.85
    """... a chain whose own end zone is already deeper than its tube (90th percentile of the excess above
    this, node spacings: it has reached the pelvis) is not continued."""
    fork_end_percentile: float = 75.0
    """... O's end gate reads this percentile of the end zone's excess, against ``fork_end_excess_scale`` x
    ``fork_max_end_excess`` (75 and 0.765 x 0.85 = 0.65 node spacings; before: the 90th against 0.85). Why: the
    90th percentile rests on the zone's deepest tenth, a few nodes: a 1.5-radius tube widened by
    ``runon_tube_tilt`` keeps 7 more nodes on subject 2's Z-cut legs (exact voxels shifted (1, 1, 1) cm) and
    moves it 0.66 -> 0.86 across the gate, the 75th 0.51 -> 0.55 (largest move over the 306 fork chains of the
    seven lattices of ``bench_segment.py --lattices``: 0.21 against 0.05). Neither (nor a median, a mean, a
    median over slabs or the end zone's radius over the tube's) separates the chains O's continuation helps from
    those it harms with a margin: on those 306 chains 21 that gain (leg - trunk voxels taken >= 20) lie above
    the lowest that loses at p90, 22 at p75 (docs/segment/fork_gate_stats.png). ``bench_segment.py --lattices``
    passing at trunk 0.87 / 0.90 / 0.93 / 0.95, with ``runon_tube_tilt`` 1 (on with this gate), summed over the
    seven lattices: 122 / 118 / 102 / 70 -> 122 / 119 / 104 / 77 (aligned 2 cm unchanged; the only loss aligned
    1.44 cm 9 -> 8 at 0.95). The gate alone (tilt off): 122 / 118 / 102 / 70 -> 121 / 118 / 103 / 74 (shifted
    (0.5, 1.3, 0.7) cm 16 -> 15 at 0.87). O runs after ``Segmentation.core``, so end to end only the tilt counts
    (``runon_tube_tilt``). 90 / 1.0: the gate as before."""
    fork_end_excess_scale: float = 0.765
    """... the end gate's bound as a multiple of ``fork_max_end_excess`` (so that it follows that field's
    resolution scaling, ``reference_voxel_m``); 0.765 x 0.85 = 0.65 node spacings at 2 cm."""
    junction_solids: bool = True
    """Re-decide the voxels near each limb chain's attached end by solids: each goes to the limb's tube or to
    the trunk, whichever it lies deeper in (synth's truth: the solid a point lies deepest in), so the legs
    reach up beside the pelvis and the head down its neck (departure S, ``segment/_solids.py``; which chains:
    ``junction_limbs``). It
    runs on the finished chains after ``fork_chains``; the chains as grown are kept in
    ``Segmentation.core``. On by default since register reads ``Segmentation.core`` (T): exact voxels, the 24
    open cases at 2 cm, with ``fork_chains`` the trunk's mean purity 0.932 -> 0.941 and the six-chain test's
    cases passing with the trunk at 0.95 9 -> 12 of 24 (2 with neither), the arms' purity unchanged; end to end
    (standard suite) identical. Before T, register fitted the re-decided chains and lost sit s3's
    registration and 4.7 mm of neck accuracy (docs/register.md, "O and S end to end")."""
    junction_limbs: str = "necks"
    """... which limb chains are re-decided: ``"forks"``, the two chains of a fork only (the legs: the pairs
    ``fork_chains`` finds); ``"necks"``, those and every other chain the body widens around at its attached
    end (in at least ``junction_neck_min_fraction`` of ``junction_sectors`` azimuth sectors within
    ``junction_neck_reach`` radii past the end: a neck meets the shoulders and the chest all round, an arm's
    tube runs on into the shoulder's top on one side); or ``"all"`` (every grown Type 1 chain that meets the
    trunk). ``"all"`` gives the arms the shoulder's top, which is as thin as the arm and no deeper than its
    tube: exact voxels, 24 open cases, arms' mean purity 0.989 / 0.984 -> 0.983 / 0.978, subject 2's reach
    up 0.95 -> 0.92, the child carve of tests/segment/test_segment.py's small-body test 0.93 -> 0.89. The
    widening fraction at 1.5 radii: heads 0.67-1.00 (0.50 on subject 1's reach up), arms 0.17-0.42 but for
    three cases (0.50-1.00, 1-15 voxels re-decided); the head's re-decided voxels are all head (190 of 191
    over the 24 cases), the arms' 72 % arm. Trunk mean 0.939 / 0.941 / 0.945 (forks / necks / all), cases
    passing the six-chain test at trunk 0.95 11 / 12 / 12 of 24, the arms' mean unchanged with "necks"."""
    junction_neck_reach: float = 1.5
    """... with ``junction_limbs="necks"``: the sectors around a non-fork chain's axis are tested for the body
    widening within this many of its radii past the chain's end (``crease_plane``'s ``reach``)."""
    junction_neck_min_fraction: float = 0.6
    """... and the chain is re-decided when at least this fraction of them widen."""
    junction_trunk_model: str = "depth"
    """... the trunk's depth: ``"depth"``, the body's depth (distance transform) wherever the tube does not
    explain it; ``"crease"``, the distance below the plane through the crease around the limb (the trunk's
    surface extrapolated under the limb). The crease plane takes too much: trunk mean 0.956, but limbs down
    to 0.83 and 2 of the 24 open cases pass (its plane is fitted on the sectors that widen, and an arm's
    shoulder top and a leg's outer side never do)."""
    junction_zone: float = 3.0
    """... voxels of the chain past its end and of the trunk within this many limb radii of the chain's
    attached end point are re-decided."""
    junction_window: float = 1.0
    """... the limb's local tube radius is the median of (distance from the axis + body depth) over its nodes
    within this many radii (of its attached half) before its end: the neck, not the head (3.0 and 3.8 node
    spacings on the default T pose at 2 cm)."""
    junction_tol: float = 0.4
    """... ``"depth"`` model: a voxel is the limb's when the body there is at most this many node spacings
    deeper than the tube (averaged over the voxel and its grid neighbours). 24 open cases (before 63edb3b,
    whose walk s3 fix adds 0.015 to every trunk mean), 0.3 / 0.4 / 0.5 / 0.75: trunk mean 0.904 / 0.909 / 0.914 / 0.926, passing at trunk 0.95 5 / 6 / 6 / 8, limbs' minimum 0.899
    / 0.899 / 0.893 / 0.886 (0.4: star s2's arms 0.991 -> 0.954; 0.5: -> 0.949; 0.75: the T pose's arms 0.993
    -> 0.948, star s2's 0.925, the head takes the trunk's neck base, 0.964)."""
    junction_min_widening: float = 0.0
    """... only chains whose radius 2-3 local radii before the end is at least this multiple of the local
    radius are re-decided (a neck: the head's 1.26-1.48 on 23 of the 24 open cases, 1.04 on one; arms
    0.87-1.16, legs 0.80-0.96; 0 = every limb chain). At 1.2, the head alone: trunk mean 0.890 -> 0.892 on
    the 24 open cases."""
    junction_max_end_excess: float = 0.85
    """... a chain whose own end zone already lies deeper than its tube (90th percentile of the excess above
    this, node spacings; as ``fork_max_end_excess``) is left as it is."""
    junction_sectors: int = 12
    """... ``"crease"`` model: azimuth sectors around the limb's axis in which the crease is found."""
    junction_widen: float = 1.5
    """... ``"crease"`` model: a layer past the chain's end has widened (the trunk's surface) where the body
    reaches farther than the tube's radius plus this many node spacings from the axis."""
    junction_reach: float = 1.0
    """... ``"crease"`` model: sectors that do not widen within this many radii past the end are left out of
    the crease plane's fit."""
    junction_gate_as_grown: bool = False
    """S's end gate (``junction_max_end_excess``) reads the end of a leg Z cut back (``runon_cut``, by at least
    ``junction_gate_min_cut`` of its nodes) as O found it, not as O left it. Z's cut leaves the leg's end at the
    crotch; O then continues it up the thigh's wedge beside the pelvis, where the body is deeper than the chain's
    *local* tube (the thigh narrows there), so read after O the gate measured 1.10 (node spacings, 90th
    percentile) and S skipped every leg O continued; read on the cut chain, 0.32-0.33. Body shifted (1, 1, 1) cm,
    subject 2: a_pose trunk 0.946 -> 0.958, reach_up 0.945 -> 0.953 (legs 0.999 -> 0.983-0.984), both then
    passing the six-chain test (``bench_segment.py --lattices`` at trunk 0.95: 13 -> 15 on that lattice). Off:
    at (1.7, 0.4, 1.1) cm it costs reach_up s2 its leg (0.978 -> 0.941: Z cut a real run-on there, 228 nodes,
    and S then takes 38 pelvis voxels), 13 / 12 / 11 -> 12 / 11 / 10 passing at trunk 0.87 / 0.90 / 0.93; other
    lattices as before. Runs after the core (register's input): end to end identical (standard suite at four
    grid phases 84.1 % / 75 %, held out 84.7 % / 77 %), so not a gain there either."""
    junction_gate_min_cut: float = 0.06
    """... a leg counts as cut back when Z gave back at least this share of its nodes (subject 2 shifted: a_pose,
    reach_up 0.106-0.108; t_pose 0.041). A cut of a few per cent leaves a leg that had already reached the hip
    joint (aligned a_pose, subject 3: 26 of 784 nodes, 0.033; at 0.0 S then takes 28 pelvis voxels a leg, leg
    0.953 -> 0.922)."""
    junction_side_factor: float = 1.75
    """... S's ``"depth"`` model, fork chains (the legs) only: a trunk voxel beside the chain *before* its end
    (``s < 0`` along the tube's axis, inside the tube) is the leg's when the body there is at most this multiple
    of ``junction_tol`` deeper than the tube (1.0: the bound past the end; 1.75 x 0.4 = 0.7 node spacings). The
    outer / back top of a swinging thigh lies beside the leg chain's slanted end: the truth gives it to the
    thigh (a cone widening towards the hip), but the body there is 0.6-1.4 node spacings deeper than the chain's
    local tube. Aligned walk, trunk 0.948 / 0.945 / 0.948 -> 0.951 / 0.952 / 0.951 (default, s1, s2).
    ``bench_segment.py --lattices``, summed over seven lattices at trunk 0.87 / 0.90 / 0.93 / 0.95:
    126 / 122 / 107 / 79 -> 126 / 123 / 109 / 86, no lattice losing at any floor (2.0: 125 / 122 / 109 / 88,
    2.5 cm star s3's legs 0.96 -> 0.95; 2.5: 127 / 122 / 112 / 90 but aligned star's legs 0.948; 3.75: aligned
    18 at 0.87). Runs after the core: end to end unchanged."""
    remainder_segments: bool = True
    """After growing, each connected piece of the unassigned nodes larger than a segment becomes one (departure)."""
    leftover_max_hops: int = 3
    """Unassigned nodes within this many graph hops of a segment join the nearest one; the rest stay -1."""
    min_segment_fraction: float = 0.02
    """A grown chain smaller than this fraction of the nodes (or N0) is rejected; its start is not tried again."""

    # --- 3-D skeleton curve -----------------------------------------------------
    curve_samples: int = 32
    """Samples of each segment's 3-D skeleton curve."""

    # --- end graph (paper Section 2.3) -----------------------------------------
    end_distance_m: float = 0.10
    """Join two chain ends whose end caps are closer than this in 3-D (distance less both thicknesses; metres,
    for pixels in the points' units). With ``reference_body_rule="all"``, metres as the body measures them
    (``reference_voxel_m`` x the body's relative spacing a voxel), so the same join in any units."""
    end_distance_voxels: float = 4.0
    """... or closer than this many node spacings, whichever is larger."""
    end_sigma_fraction: float = 0.5
    """Probability exp(-(gap / sigma)^2 / 2) with sigma = end_sigma_fraction * threshold."""
    side_join_voxels: float = 2.0
    """A segment with no end-to-end join is joined where one of its end caps touches another segment's side: the
    end point lies within this many node spacings (plus its own end thickness) of that segment's nodes (an arm
    meeting the trunk at its side, below the trunk curve's end: run). The join goes to the other segment's end
    nearer the touch point, with the end-to-end probability of the cap-to-nodes gap; 0 turns it off (departure N)."""
    side_join_end_fraction: float = 0.4
    """... only where the touch point (the point of the other segment's curve nearest the end) lies within this
    fraction of that curve's length from one of its ends; farther in it is a T-junction, which register cuts."""

    def __post_init__(self) -> None:
        if self.connectivity not in (4, 8, 6, 18, 26):
            raise EigenbodyError(
                f"SegmentParams.connectivity: expected 6, 18 or 26 (3-D) or 4, 8 (2-D), got {self.connectivity}"
            )
        if self.weights not in ("unit", "distance"):
            raise EigenbodyError(f"SegmentParams.weights: expected 'unit' or 'distance', got {self.weights!r}")
        if self.solver not in ("auto", "arpack", "lobpcg", "dense"):
            raise EigenbodyError(
                f"SegmentParams.solver: expected auto, arpack, lobpcg or dense, got {self.solver!r}"
            )
        if self.n_dims < 1:
            raise EigenbodyError(f"SegmentParams.n_dims: expected >= 1, got {self.n_dims}")
        if self.n0 < 3:
            raise EigenbodyError(f"SegmentParams.n0: expected >= 3, got {self.n0}")
        if not self.reference_voxel_m >= 0:
            raise EigenbodyError(f"SegmentParams.reference_voxel_m: expected >= 0 (0: off), got {self.reference_voxel_m}")
        if not self.reference_coarse_trim_factor >= 0:
            raise EigenbodyError(f"SegmentParams.reference_coarse_trim_factor: expected >= 0, got {self.reference_coarse_trim_factor}")
        if self.reference_body_rule not in ("off", "coarse", "all"):
            raise EigenbodyError(f"SegmentParams.reference_body_rule: expected 'off', 'coarse' or 'all', got {self.reference_body_rule!r}")
        if not (self.reference_body_nodes > 0 or self.reference_body_rule == "off"):
            raise EigenbodyError(f"SegmentParams.reference_body_nodes: expected > 0 with reference_body_rule "
                                 f"{self.reference_body_rule!r}, got {self.reference_body_nodes}")
        if not 0 <= self.reference_body_tol < 1:
            raise EigenbodyError(f"SegmentParams.reference_body_tol: expected in [0, 1), got {self.reference_body_tol}")
        if not 0 < self.theta_max_deg < 90:
            raise EigenbodyError(f"SegmentParams.theta_max_deg: expected in (0, 90), got {self.theta_max_deg}")
        if not 0 <= self.unassigned_fraction < 1:
            raise EigenbodyError(
                f"SegmentParams.unassigned_fraction: expected in [0, 1), got {self.unassigned_fraction}"
            )
        if min(self.thin_part_radius_m, self.thin_part_buffer_m, self.thin_part_radius_fraction,
               self.thin_part_buffer_fraction) < 0:
            raise EigenbodyError(
                f"SegmentParams.thin_part_radius_m, thin_part_buffer_m, thin_part_radius_fraction, "
                f"thin_part_buffer_fraction: expected >= 0, got {self.thin_part_radius_m}, "
                f"{self.thin_part_buffer_m}, {self.thin_part_radius_fraction}, {self.thin_part_buffer_fraction}"
            )
        if self.junction_limbs not in ("forks", "necks", "all"):
            raise EigenbodyError(
                f"SegmentParams.junction_limbs: expected 'forks', 'necks' or 'all', got {self.junction_limbs!r}"
            )
        if not (self.junction_neck_reach > 0 and 0 <= self.junction_neck_min_fraction <= 1):
            raise EigenbodyError(
                f"SegmentParams.junction_neck_reach, junction_neck_min_fraction: expected > 0 and in [0, 1], got "
                f"{self.junction_neck_reach}, {self.junction_neck_min_fraction}"
            )
        if self.junction_trunk_model not in ("depth", "crease"):
            raise EigenbodyError(
                f"SegmentParams.junction_trunk_model: expected 'depth' or 'crease', got {self.junction_trunk_model!r}"
            )
        for name in ("start_norm_fallback_rank", "strand_max_degree", "thin_part_neck_conductance",
                     "thin_part_join_hops", "continued_trim_margin", "bent_tube_ball",
                     "bent_tube_max_radius_ratio", "bent_tube_factor", "bent_tube_min_length", "bent_tube_max_gain", "upper_arm_passes"):
            if getattr(self, name) < 0:
                raise EigenbodyError(f"SegmentParams.{name}: expected >= 0, got {getattr(self, name)}")
        if min(self.thin_part_fill_fraction, self.thin_part_fill_gap, self.thin_part_fill_tube,
               self.thin_part_fill_end_depth, self.thin_part_fill_max_added) < 0 or not 0 <= self.thin_part_fill_cos <= 1:
            raise EigenbodyError(
                f"SegmentParams.thin_part_fill_fraction, thin_part_fill_gap, thin_part_fill_tube, "
                f"thin_part_fill_end_depth, thin_part_fill_max_added: expected >= 0, thin_part_fill_cos in "
                f"[0, 1]; got {self.thin_part_fill_fraction}, {self.thin_part_fill_gap}, "
                f"{self.thin_part_fill_tube}, {self.thin_part_fill_end_depth}, {self.thin_part_fill_max_added}, "
                f"{self.thin_part_fill_cos}"
            )
        if self.side_join_voxels < 0 or not 0 <= self.side_join_end_fraction <= 0.5:
            raise EigenbodyError(
                f"SegmentParams.side_join_voxels, side_join_end_fraction: expected >= 0 and in [0, 0.5], got "
                f"{self.side_join_voxels}, {self.side_join_end_fraction}"
            )
        if not 0 < self.shoulder_trim_ref_near < self.shoulder_trim_ref_far:
            raise EigenbodyError(
                f"SegmentParams.shoulder_trim_ref_near, shoulder_trim_ref_far: expected 0 < near < far, got "
                f"{self.shoulder_trim_ref_near}, {self.shoulder_trim_ref_far}"
            )
        if min(self.hand_ahead_radius, self.hand_ahead_length) <= 0 or not (
                0 <= self.hand_ahead_max_open <= 1 and 0 <= self.hand_ahead_min_closed <= 1):
            raise EigenbodyError(
                f"SegmentParams.hand_ahead_radius, hand_ahead_length: expected > 0, hand_ahead_max_open, "
                f"hand_ahead_min_closed in [0, 1]; got {self.hand_ahead_radius}, {self.hand_ahead_length}, "
                f"{self.hand_ahead_max_open}, {self.hand_ahead_min_closed}"
            )
        if not (0 < self.runon_step_fraction <= 0.25 and min(self.runon_slab_half, self.runon_area_ratio,
                                                              self.runon_stay_ratio) > 0
                and min(self.runon_keep_radii, self.runon_min_bin_layers) >= 0
                and self.runon_axis_bins >= 1 and self.runon_tube_radii > 0
                and 0 <= self.runon_min_cover <= self.runon_max_cover <= 1
                and 0 <= self.runon_thick_fraction <= 1 and 0 < self.runon_min_fraction <= 1
                and 0 < self.runon_max_fraction <= 1 and -1 <= self.runon_min_rise <= 1
                and 0 <= self.runon_min_free_contact <= 1):
            raise EigenbodyError(
                f"SegmentParams.runon_*: expected runon_step_fraction in (0, 0.25], runon_slab_half, runon_area_ratio, "
                f"runon_stay_ratio > 0, runon_keep_radii, runon_min_bin_layers >= 0, runon_axis_bins >= 1, runon_tube_radii > 0, 0 <= runon_min_cover <= runon_max_cover <= 1, "
                f"runon_thick_fraction in [0, 1], runon_min_fraction and runon_max_fraction in (0, 1], runon_min_rise in [-1, 1], runon_min_free_contact in [0, 1]; got "
                f"{self.runon_step_fraction}, {self.runon_slab_half}, {self.runon_area_ratio}, {self.runon_stay_ratio}, "
                f"{self.runon_keep_radii}, {self.runon_min_bin_layers}, {self.runon_axis_bins}, {self.runon_tube_radii}, {self.runon_min_cover}, {self.runon_max_cover}, {self.runon_thick_fraction}, "
                f"{self.runon_min_fraction}, {self.runon_max_fraction}, {self.runon_min_rise}, {self.runon_min_free_contact}"
            )
        if not (0 < self.fork_end_percentile <= 100 and self.fork_end_excess_scale > 0):
            raise EigenbodyError(f"SegmentParams.fork_end_percentile: expected a percentile in (0, 100] and "
                                 f"fork_end_excess_scale > 0, got {self.fork_end_percentile}, "
                                 f"{self.fork_end_excess_scale}")
        if not (self.runon_tube_tilt >= 0 and self.runon_tube_tilt_max >= 1 and 0 <= self.junction_gate_min_cut <= 1):
            raise EigenbodyError(f"SegmentParams.runon_tube_tilt >= 0, runon_tube_tilt_max >= 1, junction_gate_min_cut in "
                                 f"[0, 1]: got {self.runon_tube_tilt}, {self.runon_tube_tilt_max}, "
                                 f"{self.junction_gate_min_cut}")
        if not self.junction_side_factor >= 1:
            raise EigenbodyError(f"SegmentParams.junction_side_factor: expected >= 1 (1: off), got "
                                 f"{self.junction_side_factor}")
        if not (0 < self.neck_max_ratio <= 1 and self.neck_widen > 1 and 0 <= self.neck_min_cover <= self.neck_max_cover <= 1
                and self.neck_min_bins >= 1):
            raise EigenbodyError(f"SegmentParams.neck_*: expected neck_max_ratio in (0, 1], neck_widen > 1, 0 <= neck_min_cover "
                                 f"<= neck_max_cover <= 1, neck_min_bins >= 1; got {self.neck_max_ratio}, {self.neck_widen}, "
                                 f"{self.neck_min_cover}, {self.neck_max_cover}, {self.neck_min_bins}")
        if not (0 < self.crotch_min_share <= 1 and 0 < self.crotch_shared_bins <= 1):
            raise EigenbodyError(f"SegmentParams.crotch_min_share, crotch_shared_bins: expected in (0, 1], got "
                                 f"{self.crotch_min_share}, {self.crotch_shared_bins}")
        if not (self.upper_arm_hanging_reach >= 0 and -1 <= self.upper_arm_hanging_max_cos <= 1
                and self.upper_arm_hanging_min_length >= 0):
            raise EigenbodyError(f"SegmentParams.upper_arm_hanging_reach, upper_arm_hanging_max_cos, "
                                 f"upper_arm_hanging_min_length: expected >= 0, in [-1, 1] and >= 0, got "
                                 f"{self.upper_arm_hanging_reach}, {self.upper_arm_hanging_max_cos}, "
                                 f"{self.upper_arm_hanging_min_length}")
        if self.residual_tol <= 0:
            raise EigenbodyError(f"SegmentParams.residual_tol: expected > 0, got {self.residual_tol}")
        if not self.own_lobpcg_below_tol >= 0:
            raise EigenbodyError(
                f"SegmentParams.own_lobpcg_below_tol: expected >= 0 (inf allowed), got {self.own_lobpcg_below_tol}"
            )

    def as_dict(self) -> dict:
        return asdict(self)
