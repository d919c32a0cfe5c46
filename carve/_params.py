"""The carving parameters: the one place every carve default is written."""

from __future__ import annotations

from dataclasses import dataclass, fields

from capture import EigenbodyError

__all__ = ["CarveParams", "OUTSIDE_IMAGE_CHOICES", "METHOD_CHOICES", "KEEP_CHOICES"]

OUTSIDE_IMAGE_CHOICES = ("no_vote", "carve")
METHOD_CHOICES = ("octree", "dense")
KEEP_CHOICES = ("largest", "min_size", "all")


@dataclass(frozen=True)
class CarveParams:
    """Parameters of :func:`carve.carve_frame`.

    Attributes
    ----------
    voxel_size_m : float
        Edge length of a voxel, metres.
    margin_m : float
        Added on every side of the automatically computed bounds, metres.
    outside_image : {"no_vote", "carve"}
        What a camera does with a voxel whose centre projects outside its image
        (or lies behind it). ``"no_vote"`` (default): the camera does not vote,
        so a camera that sees only part of the subject never cuts off what it
        cannot see; the automatic bounds (the intersection of the silhouette
        cones) keep the volume finite. ``"carve"``: the camera removes it, for
        rigs where every camera sees the whole working volume.
    tolerance : int
        A voxel survives when at most this many cameras reject it, so that one
        bad silhouette does not cut off a limb. 0 is the classical visual hull.
    min_views : int
        A voxel must project into at least this many images to be kept (with
        ``"no_vote"`` a voxel that no camera sees would otherwise be kept).
    method : {"octree", "dense"}
        ``"octree"``: coarse-to-fine carving, exactly the occupancy of
        ``"dense"``, the per-voxel numpy reference.
    keep_components : {"largest", "min_size", "all"}
        Clean-up: keep only the largest connected component, every component
        of at least ``min_component_voxels`` voxels, or all of them.
    min_component_voxels : int
        Size threshold for ``keep_components="min_size"``.
    connectivity : {1, 2, 3}
        Neighbourhood of the connected components and hole filling:
        1 = 6 face neighbours, 2 = 18, 3 = 26 (faces, edges and corners).
    fill_holes : bool
        Fill internal cavities (empty voxels not connected to the outside).
    reprojection_iou : bool
        Compute the per-camera reprojection IoU of the result.
    mask_speck_px : int
        Before the bounds and the carving, foreground components
        (8-connected) of fewer pixels than this are dropped from each mask,
        unless nothing else is left (:func:`carve.clean_masks`). 0 disables.
        A salt speck far from the subject widens that camera's cone and so
        the automatic box: in the standard suite's noisy block (0.02 %
        speckle, about 61 specks a mask) boxes of 286 x 305 x 214 voxels
        instead of 29 x 31 x 40 (noisy sit s3), spur pruning 2.2-5.9 s a
        frame instead of 0.03 s. It never changes the hull on a given grid
        (voxel for voxel the same in the noisy cases' boxes), only the box
        and so the grid's origin. Default 5: no clean mask of the standard,
        held-out or quick suite (640, 480 and 56 masks) has a second
        component (one connected body projects to one connected
        silhouette), so those cases are unchanged; it drops the 2,842
        specks of the 48 noisy masks (standard noisy 75.5 -> 75.0 %, 3 of
        6 correct either way, joint median 36.4 -> 32.7 mm: the change of
        grid origin, see ``mask_pinhole_px``).
    mask_pinhole_px : int
        Background components (4-connected) of each mask that do not touch
        the image border, of at most this many pixels and at least
        ``mask_pinhole_depth_px`` deep, are filled before carving
        (:func:`carve.clean_masks`). 0 (default) disables. A hole in one
        camera's mask cuts a cone out of the hull (with ``tolerance`` 0): in
        the standard suite's noisy block two discs of 3 px radius per mask
        cut 227-348 of the child's 1,650-1,770 voxels; with 40 the 45
        enclosed ones are filled (1,321 px; the other discs touch the
        outline) and 77-168 voxels stay cut. Not the default because a
        genuine loop can be such a hole: none of the 640 clean standard
        masks is touched (standard noisy 75.5 -> 78.0 % with 40, clean
        identical), but held-out hands_clasped s5 has one 38 px hole
        between its arms, and filling it gives 0.832 correct -> 0.749 wrong.
    mask_pinhole_depth_px : float
        Least depth of a filled pinhole: the largest distance, pixel centre
        to pixel centre, from one of its pixels to the subject. Default 2.5:
        the clean standard masks hold 578 enclosed holes of at most 40 px,
        all slivers where limbs nearly touch (depths 1, 1.41, 2 and
        2.24 px); filling them too (depth 0) puts gap voxels back between
        arm and body (clean sit s3, label accuracy 0.704 -> 0.487, wrong),
        whereas a punched 3 px disc is 3.16 px deep.
    best_of_phases : int
        The number of carve grids, each moved by ``1 / best_of_phases`` of a
        voxel along every axis (phase ``j`` grows the box by
        ``j * voxel_size_m / best_of_phases`` on every side:
        :func:`carve.grid_phase_params`), that the pipeline
        (``eigenbody.pipeline.run_frame``) carves, segments and registers,
        keeping the one whose best registration has the highest Eq. 1
        likelihood (``log10_p``). 1 (default): one grid, the classical
        visual hull. Why: where the grid falls decides how a limb 2-3 voxels
        across is voxelised, and the segmentation of such a carve changes
        with it (a chain lost in the trunk, two limbs in one chain), so one
        grid gives a result that swings with its phase: standard suite at
        ``margin_m`` 0.05 / 0.055 / 0.06 / 0.065, 85.24 / 83.18 / 84.68 /
        82.94 % label accuracy, 80 / 73 / 78 / 67 % registrations correct
        (mean 84.01 % / 74.7 %; 21 of 86 cases move by more than 0.1 of
        label accuracy). With 4, each of those four margins gives 86.02 % /
        81.4 %, joint median 26.2 mm (the four margins carve the same four
        grids); held out (subjects 5-7, nothing tuned on it) 84.76 / 83.48
        / 84.20 / 84.52 % (mean 84.24 %, 74 % correct) -> 85.96 %, 80 %
        correct, joint median 26.4 -> 25.7 mm. Off that quarter-voxel
        lattice it gains less: over eight phases (margins 0.05 to 0.0675 in
        steps of 1/8 voxel) one grid averages 83.35 % / 74 %, best of 4 (from
        0.05 and from 0.0525) 84.98 % / 78 %, and two results 1/8 voxel
        apart differ by more than 0.1 in 9 cases instead of 15; held out
        over the same eight phases 84.35 % / 74 % -> 86.11 % / 78 %. The
        likelihood is Eq. 1's
        own: nothing of the truth is used. It costs ``best_of_phases`` times
        the carve, segment and register time of a frame, hence off by
        default.
    """

    voxel_size_m: float = 0.02
    margin_m: float = 0.05
    outside_image: str = "no_vote"
    tolerance: int = 0
    min_views: int = 1
    method: str = "octree"
    keep_components: str = "largest"
    min_component_voxels: int = 27
    connectivity: int = 3
    fill_holes: bool = True
    reprojection_iou: bool = True
    mask_speck_px: int = 5
    mask_pinhole_px: int = 0
    mask_pinhole_depth_px: float = 2.5
    best_of_phases: int = 1

    def __post_init__(self) -> None:
        def bad(name: str, expected: str) -> EigenbodyError:
            return EigenbodyError(
                f"CarveParams.{name}: expected {expected}, got {getattr(self, name)!r}"
            )

        for name in ("voxel_size_m", "margin_m", "mask_pinhole_depth_px"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise bad(name, "a number")
        if not self.voxel_size_m > 0 or self.voxel_size_m == float("inf"):
            raise bad("voxel_size_m", "a positive finite number of metres")
        if not self.margin_m >= 0 or self.margin_m == float("inf"):
            raise bad("margin_m", "a finite number of metres >= 0")
        if not 0 <= self.mask_pinhole_depth_px < float("inf"):
            raise bad("mask_pinhole_depth_px", "a finite number of pixels >= 0")
        if self.outside_image not in OUTSIDE_IMAGE_CHOICES:
            raise bad("outside_image", f"one of {', '.join(OUTSIDE_IMAGE_CHOICES)}")
        if self.method not in METHOD_CHOICES:
            raise bad("method", f"one of {', '.join(METHOD_CHOICES)}")
        if self.keep_components not in KEEP_CHOICES:
            raise bad("keep_components", f"one of {', '.join(KEEP_CHOICES)}")
        for name in ("tolerance", "min_views", "min_component_voxels", "mask_speck_px",
                     "mask_pinhole_px"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise bad(name, "an integer >= 0")
        phases = self.best_of_phases
        if isinstance(phases, bool) or not isinstance(phases, int) or phases < 1:
            raise bad("best_of_phases", "an integer >= 1")
        if self.connectivity not in (1, 2, 3):
            raise bad("connectivity", "1, 2 or 3")
        for name in ("fill_holes", "reprojection_iou"):
            if not isinstance(getattr(self, name), bool):
                raise bad(name, "True or False")

    def to_dict(self) -> dict:
        """The parameters as a JSON-ready dict."""
        return {f.name: getattr(self, f.name) for f in fields(self)}
