"""Carve grids at sub-voxel phases (``CarveParams.best_of_phases``)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from capture import EigenbodyError

from ._params import CarveParams

__all__ = ["grid_phase_shift_m", "grid_phase_params", "grid_phase_bounds"]


def _check(params: CarveParams, phase: int) -> None:
    n = params.best_of_phases
    if isinstance(phase, bool) or not isinstance(phase, int | np.integer) or not 0 <= phase < n:
        raise EigenbodyError(f"grid phase: expected a whole number from 0 to {params.best_of_phases - 1} "
                             f"(CarveParams.best_of_phases = {params.best_of_phases}), got {phase!r}")


def grid_phase_shift_m(params: CarveParams, phase: int) -> float:
    """How far, metres, grid phase ``phase`` grows the box on every side.

    ``phase * voxel_size_m / best_of_phases``: phase 0 is the grid of ``params``
    itself, and the ``best_of_phases`` phases move the voxel centres by equal
    steps of ``1 / best_of_phases`` of a voxel along every axis.
    """
    _check(params, phase)
    return float(phase) * params.voxel_size_m / params.best_of_phases


def grid_phase_params(params: CarveParams, phase: int) -> CarveParams:
    """The parameters that carve grid phase ``phase`` of ``params`` (one grid: ``best_of_phases`` 1).

    The automatic bounds grow by :func:`grid_phase_shift_m` on every side
    (``margin_m`` plus the shift), which moves the box's low corner, and so
    every voxel centre, by that much along each axis.
    """
    shift = grid_phase_shift_m(params, phase)
    return replace(params, margin_m=params.margin_m + shift, best_of_phases=1)


def grid_phase_bounds(bounds_m, params: CarveParams, phase: int):
    """Explicit bounds ``(lo (3,), hi (3,))`` metres grown as :func:`grid_phase_params` grows the automatic ones.

    None (automatic bounds) stays None: :func:`grid_phase_params` moves those.
    """
    if bounds_m is None:
        return None
    shift = grid_phase_shift_m(params, phase)
    lo = np.asarray(bounds_m[0], np.float64).reshape(3) - shift
    hi = np.asarray(bounds_m[1], np.float64).reshape(3) + shift
    return lo, hi
