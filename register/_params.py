"""The parameters of the register stage: the only place their defaults are written."""

from __future__ import annotations

from dataclasses import dataclass, fields

from capture import EigenbodyError

__all__ = ["RegisterParams"]


@dataclass(frozen=True)
class RegisterParams:
    """Parameters of :func:`register.register`.

    Probabilities below are factors of Eq. 1 (they multiply the product of the
    part and connection terms); lengths given as ``_ratio`` are fractions of
    the stature estimated from the data.
    """

    min_connection_probability: float = 0.05
    """A part may attach to a junction only through a chain-end connection at
    least this probable; weaker connections prune the candidate (the paper's
    "cut down the number of permutations")."""

    geometric_link_probability: float = 0.5
    """Chain ends the end graph did not join but that lie close in 3-D get a weak
    connection of up to this probability (0 turns it off). Segmentation joins
    ends closer than a fixed distance, but where a thin limb meets a thick
    trunk the limb's end sits about a trunk half-width from the trunk chain's
    end (shoulders beside the neck), often beyond that distance."""

    geometric_link_scale: float = 1.5
    """... the weak connection is ``geometric_link_probability * exp(-d**2 / (2
    s**2))`` with ``s = scale * (thickness_a + thickness_b)``, ``d`` the 3-D
    distance between the two ends."""

    missing_part_probability: float = 1e-4
    """Factor for each part of the model that no segment plays (fewer segments
    than parts: the registration is kept, with this penalty, and says which
    part is missing)."""

    contact_floor: float = 0.05
    """An end connection that the registration does not use as a joint is a
    contact (a pseudo joint); it costs ``max(1 - p, contact_floor)``."""

    break_floor: float = 0.5
    """The same floor when one of the two ends belongs to a Type 2 (breakable)
    segment: breaking a loop-back at one end is expected, so it is cheap."""

    leftover_length_ratio: float = 0.06
    """A segment left out of the registration costs ``exp(-length / (ratio *
    stature))``: small pieces are cheap to leave unlabelled, a limb-sized one
    costs about as much as a missing part."""

    merge_min_probability: float = 0.3
    """Two segments joined end to end by a connection at least this probable may
    be merged into one chain (a limb that segmentation cut in two)."""

    merge_max_thickness_ratio: float = 3.0
    """... if their mean thicknesses differ by at most this factor (2 before: a
    leg cut at a bent knee, its thigh piece 2.2-2.6 times as thick as the
    shin, was not merged; the thickness and volume-share priors judge the
    merged chain, see docs/register.md)."""

    merge_max_turn_deg: float = 120.0
    """A merged chain whose curve turns by more than this many degrees at a join
    (the direction in which one piece arrives at its end against the one in
    which the next leaves its end) cannot play a part other than the root:
    a limb does not double back on itself (180 turns the test off). On the
    standard suite the limb merges of right registrations turn by 3-10 deg
    (a leg cut at a bent knee included); 153-166 deg were two shins joined
    at the feet in wrong ones. The root is exempt: trunk pieces cut by
    segment meet at any angle (132 deg on the quick suite's walk)."""

    max_merge_pieces: int = 3
    """Most segments merged into one chain."""

    max_splits: int = 2
    """Most chains cut at a T-junction before registering (0 turns cutting off):
    where another segment's end meets the middle of a chain (a leg that
    segmentation grew into the trunk), the chain is cut there; the two pieces
    are joined by a strong connection, so the uncut chain stays a candidate."""

    split_scale: float = 2.0
    """... an end meets a chain when it lies within this times the sum of the two
    mean thicknesses of an interior point of the chain's curve ..."""

    split_min_end_ratio: float = 0.08
    """... at least this times the segmentation's extent (and 3 thicknesses) from
    both ends of the chain."""

    split_join_probability: float = 0.95
    """Connection probability between the two pieces of a cut chain."""

    free_end_cut_ratio: float = 0.13
    """A Type 2 segment (a loop-back) with a free end, no end-graph join of p
    >= ``merge_min_probability`` at it, is also cut this times the
    segmentation's extent from that end (0 turns it off; only segments at
    least twice that long). A hand held on the head makes one Type 2 segment
    of the upper trunk, the arm and the head: the cut offers a head-length
    piece at its top; the pieces are joined by ``split_join_probability``, so
    the uncut chain stays a candidate."""

    free_end_cut_min_length_ratio: float = 1.5
    """... only a segment at least this times as long as the cut's distance
    from its end (2: hands_clasped s1's 0.53 m piece, 0.27 m cuts, stayed
    uncut)."""

    free_end_cut_min_thickness_ratio: float = 0.6
    """... only a segment at least this times as thick (arc-weighted mean
    thickness) as the thickest segment: the trunk's loop-back, not a limb's."""

    free_end_cut_min_rest_ratio: float = 0.08
    """... and only where the cut leaves at least this times the segmentation's
    extent on the other side (the margin the T-junction cut keeps from a
    chain's ends, ``split_min_end_ratio``; 0 turns the gate off): a cut near
    both ends leaves a stub that can play no part but lets the trunk swallow
    it and leave the rest out cheaply. With segment's ``fork_chains``, noisy
    hands_on_hips s3's arm piece (a T-junction piece, 0.24 m; 0.215 m with
    fork off) passed ``free_end_cut_min_length_ratio`` and was cut 0.15 m from
    its free end, leaving a 0.087 m stub (gate 0.093 m) that the trunk took:
    the left arm went missing (label accuracy 0.767 -> 0.737). On the
    standard suite every other free-end cut (14 with fork off, 14 with fork
    on) leaves at least 0.138 m against gates of 0.072-0.168 m and is made as
    before (docs/register.md, "Leg chains that reach the hip, part 2")."""

    interior_attach_factor: float = 0.3
    """A part may also attach at a join inside the root's chain (a trunk merged
    from pieces): a join in the distal half of the root's chain (by arc
    length) counts as an attachment point of its distal junction (the neck),
    its probabilities times this (0 turns it off). An arm
    hanging at the side whose upper end the trunk's segment swallowed meets
    the trunk where segment's trunk was cut, below the trunk chain's end."""

    interior_attach_both_ends: bool = False
    """... True: a join in the proximal half serves the proximal junction
    (pelvis) too. On the standard suite that let a thigh merge into the trunk
    with the other leg attached at the join (hand_on_knee s2, 70.8 -> 66.9 %);
    every join serving the distal junction lost more (sit s4 57.9 -> 44.1 %)."""

    interior_joins_at_junction: bool = True
    """True: the join ends that interior attachment serves to a junction (above)
    also stand at that junction for the contact terms, so a part hanging from
    that junction whose proximal end touches such a join pays no contact
    factor (one point, a joint, not a second touch), and neither does the
    root's own end there. False: join ends stand at no junction and every
    connection to them is a contact."""

    max_candidates: int = 50
    """Most candidates listed (the best ones). Once the list is full, the search
    prunes every branch that cannot beat the last of them, so a larger list
    costs search time, not accuracy of the best."""

    max_search_nodes: int = 200_000
    """Stop the search after visiting this many nodes of the search tree (the
    message then says "search truncated" and the best is the best found)."""

    prune_log10_ratio: float = 8.0
    """Branch and bound: a partial assignment whose final factors (attachments,
    merges, missing parts so far; every other factor is <= 1) already make it
    10**this times less probable than the best complete candidate found is not
    completed. Candidates that far behind would show as P = 0 in the report."""

    straight_limb_ratio: float = 0.025
    """A limb whose curve deviates from its chord by less than this times the
    stature is straight: its bend joint (elbow, knee) falls back to the model's
    arc-length fraction."""

    bend_from_proximal_joint: bool = False
    """Where a limb's chain runs on past its proximal joint (the hip, when segment's
    ``fork_chains`` continues the leg chains past the crotch), its ``bend`` joint (the
    knee) is read off the curve from the proximal joint on: the bend window, the chord
    and the straight limb's ``fraction`` then start at the hip wherever the chain
    starts (off: at the chain's start). Off by default, like segment's
    ``fork_chains``; meant to be switched on with it, together with
    ``joint_scale_level_gain`` (docs/register.md, "Leg chains that reach the
    hip")."""

    joint_scale_level_gain: float = 0.0
    """The joint rules' scale (``Registration.info["joint_scale_m"]``, the stature
    the chain lengths imply) counts a limb whose proximal joint has a
    ``level_ratio`` rule (the legs) by its length from its distal end to the
    level of the trunk chain's pelvis end, its prior median taken this many
    times the part's ``length.median_ratio``, instead of by its chain's
    length: where segmentation stops the leg chain (at the crotch, or past it
    to the hip with segment's ``fork_chains``) then does not move every joint.
    0 (the default): the chain lengths (``register._joints.joint_scale``). The
    value to use with ``fork_chains`` is 1.043, the median ratio of that length
    to the chain's length on the standard suite with ``fork_chains`` off; on
    truth segmentations it moves the hips 59 -> 63 mm (test_register_synth's
    limit 60), hence off (docs/register.md, "Leg chains that reach the hip")."""

    joint_scale_level_min_cos: float = 0.3
    """... a leg chain that stops below that level is prolonged along its proximal
    fifth when that rises at least this cosine towards the level; otherwise (a
    thigh held level, sitting) its chain length counts."""

    joint_scale_level_max_change: float = 0.25
    """... and so does a leg whose level length differs from its chain's length by
    more than this fraction (either way)."""

    trunk_joints: bool = True
    """Joints with a ``trunk_lateral_ratio`` rule (the shoulders) are placed from
    the trunk (``register._shoulder``: a drop below the trunk's top, averaged
    with the neck, and a half-width across it towards the arm's side) instead of
    an arm's length back from the wrist; off: the ``along`` / ``lateral_ratio``
    rules alone. Standard suite (end to end at bb4c2c0), off -> on: shoulders
    75 -> 32 mm (median), joints 32.0 -> 28.6 mm (p90 142 -> 125), label
    accuracy 83.0 -> 83.6 % (every class up; held out too). The well-placed
    shoulder needs the arms'
    ``PartSpec.junction_keep_behind_radii`` (their rounded cap behind the joint
    stays the arm's in ``_refine``; docs/register.md)."""

    trunk_joint_stature: bool = True
    """... the trunk rule's ratios multiply the registration's stature (volume
    and chains: the trunk's breadth follows the body's size); off: the joint
    scale (``info["joint_scale_m"]``, the chain lengths' fit, which the
    limb-length rules use)."""

    trunk_joint_probe_fraction: float = 0.25
    """... where no forward cue gave the subject's left axis, the arm's side is
    the direction from the trunk's end to the point of the arm's curve at this
    arc fraction."""

    side_min_offset_ratio: float = 0.01
    """A forward cue (feet, knee bend) counts only when its offset is at least
    this times the stature; the left/right call is confident when a cue counts
    and the two limbs of each pair lie clearly on either side (see below)."""

    side_min_bend_ratio: float = 0.035
    """A bend cue (knees point forward) counts only for a bend at least this times
    the stature off the limb's chord: straight legs have spurious bends of a
    few centimetres in any direction."""

    side_min_agreement: float = 0.6
    """The forward cues agree when the length of their sum is at least this
    fraction of the sum of their lengths; otherwise the call is not confident."""

    side_min_separation_ratio: float = 0.02
    """Left/right is confident for a pair only if the two limbs' proximal ends are
    this far apart (times stature) along the left axis."""

    fill_max_distance_ratio: float = 0.15
    """Unassigned nodes (junction voxels, small left-out pieces) take the label of
    the nearest labelled node through the voxel graph, up to this geodesic
    distance (times stature); farther ones stay 0."""

    absorb_max_length_ratio: float = 0.08
    """A left-out segment shorter than this (times stature) is filled like junction
    voxels; a longer one keeps label 0 (it is reported, not guessed)."""

    prune_part_slack: float = 0.5
    """The bound also counts each assigned part's prior term, evaluated at the
    volume's stature (without the volume cue: that of the best candidate so
    far), loosened by this many natural-log units (the final stature is
    refitted per candidate, so this bound is a heuristic; a larger slack
    prunes less). On the standard suite slack 0, 0.5, 1 and 2 give the same
    best candidate in every frame; 0.5 visits 0.6 times the nodes of 2."""

    junction_region_ratio: float = 0.12
    """Junction label refinement (a departure from the paper): within this
    distance (times stature) of each non-root part's proximal joint (hip,
    shoulder, neck), voxels of the root, of the part or unassigned are
    relabelled by the part's tube around its bone (the joint followed by its
    skeleton curve); 0 turns the refinement off."""

    junction_radius_scale: float = 1.0
    """... a voxel is inside the part's tube when its distance to the bone is at
    most this times the part's radius ..."""

    junction_radius_quantile: float = 0.9
    """... the radius being this quantile of the distances of the part's own
    voxels to the bone over the bone's proximal 40 % ..."""

    junction_cut_ratio: float = 0.0
    """... and past the plane across the bone through the joint, moved along the
    bone into the part by this times the radius. The part's voxels behind that
    plane go to the root (a part with ``PartSpec.junction_keep_behind_radii``
    keeps those up to that many radii behind the joint: the arms' caps)."""

    junction_max_radius_ratio: float = 3.0
    """... A part whose measured radius exceeds this times its prior thickness
    (the body model's ``thickness.median_ratio`` times stature) keeps the
    fill's labels: its bone is off its voxels (measured on synth: 0.9-2.3 on
    correct registrations, 4-15 where a joint or a chain is wrong)."""

    junction_depth_test: bool = True
    """... and (when True) no deeper in the body (its distance to the nearest
    empty voxel) than the tube explains (radius minus its distance to the
    bone) plus ``junction_depth_margin_voxels``: a voxel deeper than that lies
    inside something larger (the pelvis beside the top of the thigh) and stays
    the root's, as in "a point belongs to the solid it lies deepest in" ..."""

    junction_depth_margin_voxels: float = 1.0
    """... the margin of that depth test, in voxels."""

    proximal_fill: bool = True
    """Folded-limb label fill (a departure from the paper; after the junction
    refinement): a part with ``PartSpec.proximal_fill_ratio`` (the human legs,
    0.15) whose chain is far shorter than its prior (``z_length`` <=
    ``-proximal_fill_min_shortfall_z``) at no more than a limb's thickness
    (``z_thickness`` <= ``proximal_fill_max_z_thickness``) is taken for its
    distal piece (a shin with the foot) whose proximal piece (the thigh) the
    segmentation left in the root's segment: the root-labelled voxels within
    ``proximal_fill_ratio * stature`` of the chain's proximal end through the
    voxel graph become the part's. Sitting and crouching, the thighs lie
    against the belly and make 32-40 % of the root segment's voxels (standing:
    10-14 %). Cached standard suite (benchmarks/rerun_register.py, strict label
    accuracy): all 83.70 -> 84.36 %, other 80.87 -> 82.43, contact 81.04 ->
    81.14, noisy 73.67 -> 74.51, open unchanged; crouch s1 0.645 -> 0.793,
    crouch s3 0.706 -> 0.840, crouch s4 0.553 -> 0.655, sit s1 0.692 ->
    0.739, sit s3 0.666 -> 0.705, kneel s2 0.615 -> 0.646, arms_crossed s3
    0.787 -> 0.810, noisy hands_on_hips s3 0.767 -> 0.817; no case lower,
    registrations and joints unchanged (labels only). A reach of 0.2 / 0.25
    (node labels, prototype) gains less / loses on crouch s1 (0.731 / 0.595
    against 0.789 at 0.15): the ball grows into the belly. False switches it
    off."""

    proximal_fill_min_shortfall_z: float = 2.0
    """... the chain's length z-score (against the part's prior at the
    candidate's stature) at most minus this. Complete legs of children (synth
    subject 3, shorter legs for their height) have -1.05 to -1.65: at 1.2
    walk s3 (-1.48) loses 4.5 points, run s3 6.6, kneel s3 6.9; at 1.0
    stand s3 loses 8.5. 1.5 gains a little more (all 84.52 %: hand_on_knee
    s3 +4.2, kneel s4 +5.1) but sits 0.02 from walk s3's complete leg; the
    shin-only legs that gain at 2.0 have -2.15 to -4.2."""

    proximal_fill_max_z_thickness: float = 1.0
    """... and its thickness z-score at most this: a shin has -1.6 to +0.1;
    a piece of the trunk taken for a leg (hand_on_knee s2, +2.7) is left
    alone (with the gate at 3 it loses 2.9 points)."""

    proximal_fill_joints: bool = True
    """Joints of folded limbs (after ``proximal_fill``; a departure from the
    paper): a part the fill extended by at least
    ``proximal_fill_joints_min_share`` of the segmentation's nodes (the thigh
    of a crouch: its chain is the lower shin with the foot) gets its knee
    ``(1 - 0.47) * 0.46 * stature`` up the chain from the ankle (on along the
    chain's proximal tangent past its end) and its hip ``0.47 * 0.46 *
    stature`` from the knee towards the filled voxels (the model's bend
    ``fraction`` and proximal ``extend_ratio``; the registration's stature,
    not the chain-length joint scale, which the short legs shrink); the
    skeleton curve starts at that hip, and the pelvis (the hips' mean)
    follows. Without it the hip is put near the chain's proximal end, 0.08-
    0.25 m below the knee. Cached standard suite (benchmarks/rerun_register.py
    --joints; joint median / p90 mm): other 28.0 / 184.0 -> 27.9 / 151.4,
    all 28.0 / 124.2 -> 28.0 / 119.4 (hips' p90 210 / 189 -> 164 / 139),
    other classes and labels unchanged; crouch s1 83 / 424 -> 76 / 112,
    crouch s3 110 / 195 -> 88 / 151, crouch s4 212 / 394 -> 53 / 249; no
    other case changes. Held out: other p90 199.9 -> 182.7, all 140.0 ->
    132.4 (crouch s6 354 / 377 -> 59 / 81, the only case that changes).
    False switches it off."""

    proximal_fill_joints_min_share: float = 0.0
    """... the share of the segmentation's nodes the fill must have given
    the part (crouch's legs 0.13-0.16; sit s1, sit s3, kneel s2,
    arms_crossed s3, noisy hands_on_hips s3: 0.022-0.067). 0: no share
    gate; ``proximal_fill_joints_min_reach`` is the gate. At 0.1 (the
    default before the reach gate) only crouch's legs get the rule: on the
    cached standard suite (benchmarks/rerun_register.py --joints; joint
    median / p90 mm) noisy 36.4 / 157.1 -> 42.1 / 157.1, other p90 149.1 ->
    151.4; held out open p90 67.5 -> 68.6, contact 149.6 -> 156.5, all
    130.6 -> 132.4."""

    proximal_fill_joints_min_reach: float = 0.15
    """... and the share of the filled points that must lie farther than
    half a thigh (``0.5 * 0.47 * 0.46 * stature``) from the knee, the points
    the hip's direction is taken from: a fill that reaches up the thigh.
    Where the fill only rings the knee (sit s3's legs 0.00 / 0.07,
    arms_crossed s3 0.00, sit s1 0.00-0.02, held-out sit s6 0.10 and sit s7
    0.00-0.09) its points say nothing of the thigh's direction (sit s3's
    hips went to the shin's side: 194 / 190 -> 316 / 270 mm) and the leg
    keeps its joints; crouch's legs 0.17-0.52, noisy hands_on_hips s3's
    right leg 0.40, held-out run s6 0.24, arms_at_sides s7 0.28, sit s6's
    left 0.46 pass. With the share gate at 0, against the share gate 0.1
    alone: standard noisy median 42.1 -> 36.4 mm, other p90 151.4 ->
    149.1, all 28.0 / 119.4 -> 27.9 / 119.1, labels unchanged (noisy
    hands_on_hips s3 78.3 -> 27.5 median, kneel s2 p90 450 -> 517: a wrong
    registration, whose fill is floor-level voxels); held out open p90
    68.6 -> 67.5, contact 156.5 -> 149.6, all 132.4 -> 130.6 (run s6 p90
    167 -> 96, arms_at_sides s7 190 / 335 -> 49 / 218, sit s6 p90 410 ->
    365). 0 switches the gate off."""

    proximal_fill_joints_lateral_ratio: float = 0.05
    """... and that hip is then put this share of the stature across the
    body (along the subject's left) from the root chain's proximal end, on
    the knee's side (synth's hips: ``hip_frac / 2`` = 0.05); 0 keeps the
    hip where the filled voxels put it, often near the middle: crouch s1
    76 / 112 -> 83 / 128 mm, crouch s4 53 / 249 -> 86 / 256, held-out crouch
    s6 59 / 81 -> 65 / 104, but crouch s3 (a child) 88 / 151 -> 68 / 144."""

    proximal_fill_joints_root_thigh: bool = True
    """Sitting legs (a departure from the paper): a filled leg whose fill
    only rings the knee (``proximal_fill_joints_min_reach``; sitting, the
    thigh stays in the root's segment and the root's skeleton curve starts
    at the knees) gets the knee of ``proximal_fill_joints`` and its hip on
    the root's curve: where one end of that curve lies within a thigh
    (``0.47 * 0.46 * stature``) of the knee, the first point along the curve
    from that end a thigh from the knee, then put
    ``proximal_fill_joints_lateral_ratio * stature`` across the body from
    it, on the knee's side. Cached (benchmarks/rerun_register.py --joints;
    joint median / p90 mm; labels and correct unchanged): standard other
    p90 149.1 -> 138.3, all 119.1 -> 117.4 (hips' p90 164 / 139 -> 150 /
    120, pelvis 195 -> 141), other classes unchanged; sit s1 86 / 448 -> 86
    / 159 (hips 446 / 410 -> 158 / 160), sit s3 55 / 190 -> 35 / 62, but
    two standing children whose chains reached the knee lose it to the
    shin-length knee: arms_crossed s3 p90 59 -> 72, noisy hands_on_hips s3
    median 27.5 -> 43.9. Held out: contact p90 149.6 -> 130.9, other 182.7
    -> 145.6, all 130.6 -> 121.3 (sit s6, sit s7, hand_on_head s7,
    arms_at_sides s7 better; no case worse). False leaves such legs their
    joints at the chain's top."""

    upright_weight: float = 1.0
    """Weight of the world-up term: each part with a ``rise`` prior in the body
    model adds ``upright_weight * log N(cos; mean, sigma)`` for the cosine
    between its proximal-to-distal chord and world +z (docs/conventions.md).
    Without it Eq. 1 cannot tell a body from the same body upside down
    (arms as legs, head as trunk). 0 switches it off (the paper's Eq. 1)."""

    volume_weight: float = 1.0
    """Weight of the volume-share term (a departure from the paper): each part
    with a ``volume`` prior in the body model (the human trunk) adds
    ``volume_weight * log N(z)``, ``z = (log(share) - log(median_ratio)) /
    sigma``, for the share of the segmentation's nodes its chain holds. The
    thickness prior sees a chain's median radius only; this sees its mass: a
    trunk chain holds about half the body, a blob of folded thighs or a limb
    a tenth. 0 switches it off."""

    align_weight: float = 1.0
    """Weight of the alignment term (a departure from the paper): each part with
    an ``align`` prior in the body model (the human head) adds ``align_weight *
    log N(cos; mean, sigma)`` for the cosine between its proximal-to-distal
    chord and the root's chord (proximal to distal junction end). The head
    continues the trunk's line in any pose; clasped hands in front of the
    chest, which the world-up prior takes for a head, stick out of it. 0
    switches it off."""

    stature_volume_sigma: float = 0.08
    """Stature from the body's volume (a departure from the paper): the priors
    predict a volume ``S**3 * sum_i 2 pi t_i**2 l_i`` (each part a solid
    cylinder; ``t``, ``l`` the thickness and length median ratios), and the
    nodes' volume gives ``S``. Every candidate's stature is the weighted mean
    of that (weight ``1 / this**2``, natural-log units) and the stature each
    assigned chain's length implies (weight ``1 / sigma_length**2``). 0 turns
    the volume cue off (stature from the chain lengths only)."""

    stature_volume_fill: float = 1.02
    """... ``S = (V / sum)**(1/3) / this``: measured volume over the priors'
    volume, cube root (1.02 median on synth's human subjects through carve and
    segment; the junction voxels belong to no chain)."""

    hidden_arms: bool = True
    """Arms hidden in the trunk's segment (``register._hidden``, a departure
    from the paper). On a visual hull of arms hanging against the sides,
    carving fills the crease between arm and torso and segmentation finds no
    arm chain (docs/segment.md, "Contact poses"): the registration has the arm
    missing and the trunk holds its voxels. On: a missing part whose proximal
    joint has a ``trunk_lateral_ratio`` rule (the arms), once the subject's
    left axis is known, takes the trunk-labelled nodes of the lateral slab
    below the trunk rule's shoulder point where the trunk there is wider than
    a trunk without an arm at its side (the gates below). Labels only by
    default (``hidden_arm_joints``); the candidate (Eq. 1) does not change, the
    part stays in ``missing_parts``, and the message says "arm recovered from
    the trunk's side: model prior, not a chain". Register rerun on cached
    segmentations (``benchmarks/rerun_register.py``, caches at 8fc900a),
    off -> on, strict label accuracy % / registrations correct %: standard
    open 92.65 / 92 -> 92.88 / 100, contact 81.13 / 33 -> 82.22 / 54, other
    82.42 / 72 -> 83.43 / 84, noisy 74.43 / 17 -> 75.49 / 50, all 84.36 / 63
    -> 85.17 / 78; held out open 85.98 / 78 -> 86.31 / 89, contact 80.92 / 33
    -> 81.31 / 39, other 81.53 / 67 -> 82.64 / 79, all 82.68 / 60 -> 83.34 /
    70; joints unchanged; no registration correct -> wrong, no case lower by
    more than 0.4 points (held-out hand_on_knee s7). arms_at_sides s1-s3 +6 to
    +9 points, bow s2-s4 +7 to +9, crouch s4 +6.5 (docs/register.md)."""

    hidden_arm_top_ratio: float = 0.03
    """... the band of trunk nodes searched starts this far (stature ratio)
    above the trunk rule's shoulder point ..."""

    hidden_arm_length_ratio: float = 0.35
    """... and ends this far below it, along the trunk's chord (the arm hangs
    along the trunk; the hand beside the thigh is not the trunk's)."""

    hidden_arm_edge_quantile: float = 0.98
    """... the band's lateral edge is this quantile of the nodes' offsets across
    the trunk's curve (at each node's height), towards the arm's side ..."""

    hidden_arm_min_half_width_ratio: float = 0.10
    """... the arm is recovered only where that edge lies at least this far
    (stature ratio) from the trunk's curve: a trunk with no arm at its side is
    narrower. Standard suite, the missing arms' edges: 0.102-0.107 on
    arms_at_sides s1-s3 and 0.109-0.118 on bow s2-s4 (the arms there, 77-100 %
    of the slab's nodes), 0.072-0.097 on hand_on_head (the arm on the head,
    6-8 %). 0.09 also recovers arms_crossed s1 (+2.8 points) but costs
    sit s4 3.2 points and noisy sit s3 2.8 (without the next gate also
    hand_on_head s1 / s2 3.3 / 2.6)."""

    hidden_arm_min_excess_ratio: float = 0.005
    """... and, where the other arm of the pair was found (its chain, so its
    voxels are not the trunk's), at least this much (stature ratio) farther
    out than the trunk's edge on that other side, in the same band. The arm on
    the head of held-out hand_on_head s7 (edge 0.106, the other side 0.115,
    6 % of the slab arm: -4.1 points without this gate) is left alone; walk
    s4 / s7 (+0.017 / +0.010) and noisy walk s3 (+0.007) are recovered; 0.01
    loses noisy walk s3 and held-out walk s7 (+2.2 / +2.0 points)."""

    hidden_arm_width_scale: float = 0.5
    """... the nodes within this many model arm diameters (``2 * sqrt(2) *
    thickness.median_ratio * S``) of the edge become the arm's: the arm's outer
    half, where the slab is the arm's and not the torso's side. Standard
    suite, arms_at_sides s1: 1.0 -> 40 % of the relabelled nodes are arm
    (the registration stays wrong), 0.5 -> 80 % (correct). All, strict
    accuracy % / correct %: 1.0 84.77 / 72 (arms_at_sides s1 -10 points
    against 0.5), 0.6 85.19 / 78, 0.5 85.17 / 78; held out 82.87 / 65, 83.32
    / 70, 83.34 / 70."""

    hidden_arm_joints: bool = False
    """... a recovered arm also gets a straight prior skeleton and its joints:
    the shoulder at the trunk rule's point, the wrist the ``along`` rule's
    ``extend_ratio * S`` (0.33) from it along the slab's principal direction,
    the elbow at the bend rule's ``fraction`` (0.53) of that. Off by default:
    right for arms that hang (arms_at_sides s1-s3 and bow s2-s4: shoulder /
    elbow / wrist 22-100 mm), far off where the arm does not (arms crossed,
    hand on the knee, crouching: wrists 140-590 mm), and joints that were
    missing do not count in the medians: on, the standard suite's joint
    median 28.0 -> 29.8 mm (p90 116.5 -> 120.6), noisy 36.4 -> 45.7; held
    out 26.2 -> 27.4 (p90 121.3 -> 130.7)."""

    raised_arms: bool = True
    """An arm raised onto the head, recovered from the head's side
    (``register._raised``, a departure from the paper). With one hand on the
    head the arm, head and neck form a loop; segmentation grows no chain for
    the arm, register takes the loop's free-end piece as the head and the arm
    is missing, its voxels labelled head. On: a missing arm (a part whose
    proximal joint has a ``trunk_lateral_ratio`` rule) takes the head-labelled
    nodes above the shoulders that lie more than a head's width towards its
    side, where the head part is far wider than a head (the gates below).
    Labels only: no skeleton or joints, the part stays in ``missing_parts``,
    and the message says "arm recovered from the head's side: model prior,
    not a chain". Figures: see ``raised_arm_min_width_ratio``."""

    raised_arm_min_height_ratio: float = 0.10
    """... the head-labelled nodes looked at lie at least this far (stature
    ratio) above the trunk rule's shoulder point, along the trunk's chord:
    above the shoulders, so that a head chain that runs into the chest is not
    measured at the shoulders' width (standard carves arms_crossed s4,
    arms_at_sides s4, hands_clasped s2: head-node width 0.175-0.209 from 0.04,
    0.076-0.079 from 0.10). 0.08: hand_on_head s3 (child) -2.6 points against
    off (its head piece holds trunk and left-arm nodes up to 0.12)."""

    raised_arm_min_width_ratio: float = 0.17
    """... the arm is recovered only where those nodes' lateral width (the
    ``hidden_arm_edge_quantile`` of their offsets across the body minus the
    opposite quantile) is at least this (stature ratio), on the arm's side of
    their median. Standard suite, every registration with an arm missing
    (36 arms in 23 cases): plain heads 0.062-0.120 (the widest noisy sit s3),
    hand_on_head s1-s3 carves 0.208 / 0.214 / 0.265 (the model's head is
    ``2 sqrt 2 * 0.026 = 0.074`` wide); 0.15 gives the same results. Standard
    suite end to end on cached segmentations (``benchmarks/rerun_register.py
    run``), off -> on, strict label accuracy % / registrations correct %:
    contact 82.22 / 54 -> 82.55 / 62, all 85.17 / 78 -> 85.27 / 80;
    hand_on_head s1 0.821 -> 0.845 and s2 0.832 -> 0.870 (both now correct),
    s3 0.717 -> 0.734; no other case changes; joints unchanged. Held out:
    contact 81.31 / 39 -> 81.78 / 56, all 84.63 / 72 -> 84.77 / 77,
    hand_on_head s5-s7 now correct (+2.4 to +3.2 points; widths 0.207-0.218,
    every other arm tried 0.067-0.082), no other case changes (figures in
    docs/register.md)."""

    raised_arm_head_width_ratio: float = 0.12
    """... and the nodes farther towards the arm's side than the head's far
    edge (the opposite quantile) plus this (stature ratio) become the arm's:
    1.6 model head widths. hand_on_head carves s1 / s2 / s3: 302 / 225 / 123
    nodes relabelled, 301 / 217 / 75 of them arm. 0.10: s3 0.711 (-0.6
    points against off, 0.734 here), s1 / s2 +0.4 / 0.0 points; 0.08: s3
    0.686."""

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in ("max_merge_pieces", "max_candidates", "max_splits", "max_search_nodes"):
                if not isinstance(v, int) or v < (0 if f.name == "max_splits" else 1):
                    raise EigenbodyError(f"RegisterParams.{f.name}: expected a positive integer, "
                                         f"found {v!r}")
                continue
            if not isinstance(v, (int, float)) or not v >= 0:
                raise EigenbodyError(f"RegisterParams.{f.name}: expected a number >= 0, found {v!r}")
        for name in ("min_connection_probability", "missing_part_probability", "contact_floor",
                     "break_floor", "merge_min_probability", "split_join_probability"):
            if getattr(self, name) > 1:
                raise EigenbodyError(f"RegisterParams.{name}: expected a probability in [0, 1], "
                                     f"found {getattr(self, name)!r}")
        if self.merge_max_turn_deg > 180:
            raise EigenbodyError("RegisterParams.merge_max_turn_deg: expected an angle in [0, 180], "
                                 f"found {self.merge_max_turn_deg!r}")
        if self.hidden_arm_edge_quantile > 1:
            raise EigenbodyError("RegisterParams.hidden_arm_edge_quantile: expected a quantile in "
                                 f"[0, 1], found {self.hidden_arm_edge_quantile!r}")
        if self.merge_max_thickness_ratio < 1:
            raise EigenbodyError("RegisterParams.merge_max_thickness_ratio: expected >= 1, "
                                 f"found {self.merge_max_thickness_ratio!r}")
