"""One frame on several carve grids at sub-voxel phases; the most probable registration wins.

``CarveParams.best_of_phases = N > 1`` makes :func:`eigenbody.pipeline.run_frame`
call :func:`run_frame_phases`: the frame is carved on ``N`` grids, phase ``j``
moved by ``j / N`` of a voxel along every axis (:func:`carve.grid_phase_params`,
:func:`carve.grid_phase_bounds`), each grid is segmented and registered, and
the result whose best registration has the highest Eq. 1 likelihood
(``Registration.best.terms["log10_p"]``, the product of every part's priors,
attachments, contacts, leftovers and missing parts) is returned whole: its
grid, labels, segmentation, registration and joints. Ties go to the lowest
phase (phase 0 is the grid of the parameters as given). Where no phase
registers, phase 0's result is returned. The message starts with the phase
chosen and every phase's likelihood; the timings are the sums over the phases.
"""

from __future__ import annotations

import math
from dataclasses import replace

__all__ = ["run_frame_phases", "registration_log10_p"]


def registration_log10_p(result) -> float:
    """Eq. 1's log10 likelihood of a frame result's best registration; -inf when it has none."""
    reg = getattr(result, "registration", None)
    if not result.ok or reg is None or not reg.ok or reg.best is None:
        return -math.inf
    value = reg.best.terms.get("log10_p") if isinstance(reg.best.terms, dict) else None
    if value is None or not math.isfinite(float(value)):
        return -math.inf
    return float(value)


def run_frame_phases(rig, frame, config, model):
    """Run ``frame`` on ``config["carve"].best_of_phases`` carve grids and keep the most probable registration.

    Parameters
    ----------
    rig : capture.Rig
    frame : capture.Frame
    config : eigenbody Config
        Its ``carve.best_of_phases`` (> 1) is the number of grids.
    model : register body model

    Returns
    -------
    FrameResult
        The chosen phase's result (on its own grid), its message prefixed by
        ``"grid phase j of N (best registration's log10 P by phase a / b / ...): "``.
    """
    import carve

    from .pipeline import run_frame

    cp = config["carve"]
    n = cp.best_of_phases
    bounds = config["pipeline"].carve_bounds()
    results, scores = [], []
    for j in range(n):
        sections = {"carve": carve.grid_phase_params(cp, j)}
        pb = carve.grid_phase_bounds(bounds, cp, j)
        if pb is not None:
            sections["pipeline"] = replace(config["pipeline"], bounds_m=tuple(float(v) for v in (*pb[0], *pb[1])))
        res = run_frame(rig, frame, config.replace(**sections), model)
        results.append(res)
        scores.append(registration_log10_p(res))
    best = max(range(n), key=lambda j: (scores[j], -j))
    chosen = results[best]
    timings: dict[str, float] = {}
    for res in results:
        for k, v in res.timings_s.items():
            timings[k] = timings.get(k, 0.0) + float(v)
    shown = " / ".join("none" if not math.isfinite(s) else f"{s:.2f}" for s in scores)
    if math.isfinite(scores[best]):
        note = f"grid phase {best} of {n} (best registration's log10 P by phase {shown})"
    else:
        note = f"no grid phase of {n} registered; phase 0's result"
    return replace(chosen, message=f"{note}: {chosen.message}", timings_s=timings)
