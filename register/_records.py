"""Records produced by the register stage (read by eigenbody for output and scoring)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Candidate", "Registration"]


@dataclass(frozen=True)
class Candidate:
    """One registration considered: which segment (and orientation) plays each part.

    ``assignment`` maps part name -> (segment id, end that attaches to the
    parent part, or -1 for the trunk); parts missing from it were not found.
    ``probability`` is Eq. 1's product (normalised over the candidates);
    ``terms`` holds its factors for the report.
    """

    assignment: dict
    probability: float
    terms: dict = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class Registration:
    """The result of :func:`register.register`.

    Attributes
    ----------
    ok : bool
        False when no registration had non-zero probability; ``message`` says why.
    message : str
    labels : (n,) uint8
        Part label id of each segmentation node (``capture.PART_IDS``), 0 = unassigned.
    best : Candidate or None
    candidates : tuple of Candidate
        Every candidate considered, best first.
    skeleton_world : dict part name -> (s, 3) float64
        A 3-D skeleton curve per found part, from its proximal to its distal end (metres).
    joints_world : dict joint name -> (3,) float64
        Joint estimates (``capture.JOINTS``), metres; missing joints are absent.
    left_right_confident : bool
        Whether the left/right call is backed by the data (see ``message``).
    stature_m : float
        The stature estimated from the data, used to scale the priors.
    missing_parts : tuple of str
    info : dict
        Timing, number of candidates, merges made, pieces left unlabelled.
    """

    ok: bool
    message: str
    labels: np.ndarray
    best: Candidate | None
    candidates: tuple[Candidate, ...]
    skeleton_world: dict
    joints_world: dict
    left_right_confident: bool
    stature_m: float
    missing_parts: tuple[str, ...] = ()
    info: dict = field(default_factory=dict)
