"""The voxel grid record.

Index order is ``(i, j, k)`` along world ``(x, y, z)``; arrays have shape
``(nx, ny, nz)``. The centre of voxel ``(i, j, k)`` is
``origin_m + voxel_size_m * (i, j, k)``: ``origin_m`` is the centre of voxel
``(0, 0, 0)``, not a corner.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from capture import EigenbodyError

__all__ = ["VoxelGrid"]

NPZ_FORMAT = "eigenbody-voxelgrid"
NPZ_VERSION = 1


@dataclass(frozen=True, eq=False)
class VoxelGrid:
    """An occupancy grid in the world frame.

    Parameters
    ----------
    origin_m : (3,) float64
        World position (metres) of the centre of voxel (0, 0, 0).
    voxel_size_m : float
        Edge length of a voxel, metres.
    occupancy : (nx, ny, nz) bool
        True where the visual hull holds the voxel centre.
    """

    origin_m: np.ndarray
    voxel_size_m: float
    occupancy: np.ndarray

    def __post_init__(self) -> None:
        origin = np.asarray(self.origin_m, dtype=np.float64).reshape(-1)
        if origin.shape != (3,) or not np.all(np.isfinite(origin)):
            raise EigenbodyError(f"VoxelGrid: origin_m must be 3 finite numbers, got {self.origin_m}")
        size = float(self.voxel_size_m)
        if not np.isfinite(size) or size <= 0:
            raise EigenbodyError(f"VoxelGrid: voxel_size_m must be positive, got {self.voxel_size_m}")
        occ = np.asarray(self.occupancy)
        if occ.ndim != 3:
            raise EigenbodyError(f"VoxelGrid: occupancy must be 3-D, got shape {occ.shape}")
        occ = occ.astype(bool, copy=False)
        object.__setattr__(self, "origin_m", origin)
        object.__setattr__(self, "voxel_size_m", size)
        object.__setattr__(self, "occupancy", occ)

    @property
    def shape(self) -> tuple[int, int, int]:
        return tuple(self.occupancy.shape)  # type: ignore[return-value]

    @property
    def count(self) -> int:
        """Number of occupied voxels."""
        return int(np.count_nonzero(self.occupancy))

    @property
    def volume_m3(self) -> float:
        return self.count * self.voxel_size_m**3

    @property
    def bounds_m(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi): world box covered by the grid's voxels (outer faces), metres."""
        lo = self.origin_m - 0.5 * self.voxel_size_m
        hi = lo + self.voxel_size_m * np.asarray(self.shape)
        return lo, hi

    def index_to_world(self, ijk: np.ndarray) -> np.ndarray:
        """(n, 3) int indices to (n, 3) float64 world centres (metres)."""
        return self.origin_m + self.voxel_size_m * np.asarray(ijk, dtype=np.float64)

    def world_to_index(self, points_world: np.ndarray) -> np.ndarray:
        """(n, 3) world points to (n, 3) int64 index of the voxel holding each (may be out of range)."""
        p = np.asarray(points_world, dtype=np.float64).reshape(-1, 3)
        return np.floor((p - self.origin_m) / self.voxel_size_m + 0.5).astype(np.int64)

    def occupied_indices(self) -> np.ndarray:
        """(n, 3) int64 indices of occupied voxels, in C order of the array."""
        return np.argwhere(self.occupancy).astype(np.int64)

    def occupied_centers(self) -> np.ndarray:
        """(n, 3) float64 world centres (metres) of occupied voxels, same order as ``occupied_indices``."""
        return self.index_to_world(self.occupied_indices())

    # ------------------------------------------------------------------ files
    def to_npz(self, path: str | os.PathLike) -> Path:
        """Write the grid as a compressed ``.npz`` (read back with :meth:`from_npz`).

        Arrays: ``occupancy`` (nx, ny, nz) bool, ``origin_m`` (3,) float64,
        ``voxel_size_m`` () float64, ``format`` and ``version``.
        """
        path = Path(path)
        with open(path, "wb") as fh:
            np.savez_compressed(
                fh,
                format=np.array(NPZ_FORMAT),
                version=np.array(NPZ_VERSION),
                origin_m=self.origin_m,
                voxel_size_m=np.array(self.voxel_size_m),
                occupancy=self.occupancy,
            )
        return path

    @classmethod
    def from_npz(cls, path: str | os.PathLike) -> VoxelGrid:
        """Read a grid written by :meth:`to_npz`.

        Raises
        ------
        EigenbodyError
            Missing, unreadable or foreign file, or invalid contents.
        """
        path = Path(path)
        if not path.is_file():
            raise EigenbodyError(f"{path}: voxel grid file not found")
        try:
            with np.load(path, allow_pickle=False) as z:
                data = {k: z[k] for k in z.files}
        except Exception as exc:
            raise EigenbodyError(f"{path}: cannot read voxel grid (.npz): {exc}") from exc
        fmt = str(data.get("format", ""))
        if fmt != NPZ_FORMAT:
            raise EigenbodyError(f"{path}: 'format' must be {NPZ_FORMAT!r}, got {fmt!r}")
        version = int(data.get("version", -1))
        if version != NPZ_VERSION:
            raise EigenbodyError(
                f"{path}: unknown voxel grid version {version}; this eigenbody reads {NPZ_VERSION}"
            )
        missing = [k for k in ("origin_m", "voxel_size_m", "occupancy") if k not in data]
        if missing:
            raise EigenbodyError(f"{path}: missing array(s) {', '.join(missing)}")
        if data["occupancy"].dtype != bool:
            raise EigenbodyError(
                f"{path}: occupancy must be bool, got {data['occupancy'].dtype}"
            )
        try:
            return cls(data["origin_m"], float(data["voxel_size_m"]), data["occupancy"])
        except EigenbodyError as exc:
            raise EigenbodyError(f"{path}: {exc}") from exc

    def write_ply_points(self, path: str | os.PathLike) -> Path:
        """Write the occupied voxel centres as a binary PLY point cloud (float64 x y z, metres)."""
        pts = self.occupied_centers()
        header = (
            "ply\nformat binary_little_endian 1.0\ncomment eigenbody voxel centres, metres\n"
            f"element vertex {pts.shape[0]}\nproperty double x\nproperty double y\n"
            "property double z\nend_header\n"
        )
        path = Path(path)
        with open(path, "wb") as fh:
            fh.write(header.encode("ascii"))
            fh.write(pts.astype("<f8").tobytes())
        return path

    def surface_mesh(self) -> tuple[np.ndarray, np.ndarray]:
        """The occupancy's boundary as a closed triangle mesh (marching cubes at 0.5).

        Returns
        -------
        vertices_world : (n, 3) float64
            Metres, world frame.
        faces : (m, 3) int64
            Counter-clockwise seen from outside (normals point out).
        """
        from skimage.measure import marching_cubes

        if not self.occupancy.any():
            return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
        idx = np.argwhere(self.occupancy)
        lo, hi = idx.min(axis=0), idx.max(axis=0) + 1
        sub = self.occupancy[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]]
        vol = np.pad(sub, 1, constant_values=False).astype(np.float32)
        verts, faces, _, _ = marching_cubes(vol, level=0.5)
        verts_world = self.index_to_world(verts.astype(np.float64) - 1 + lo)
        # scikit-image orients faces towards decreasing values; flip to outward.
        faces = faces[:, ::-1].astype(np.int64)
        return verts_world, faces

    def write_mesh(self, path: str | os.PathLike) -> Path:
        """Write :meth:`surface_mesh` as ``.ply`` (binary) or ``.obj`` (text), by suffix."""
        path = Path(path)
        suffix = path.suffix.lower()
        if suffix not in (".ply", ".obj"):
            raise EigenbodyError(f"{path}: mesh file must end in .ply or .obj, got {suffix!r}")
        verts, faces = self.surface_mesh()
        with open(path, "wb") as fh:
            if suffix == ".obj":
                fh.write(b"# eigenbody voxel grid surface, metres\n")
                np.savetxt(fh, verts, fmt="v %.9g %.9g %.9g")
                np.savetxt(fh, faces + 1, fmt="f %d %d %d")
            else:
                header = (
                    "ply\nformat binary_little_endian 1.0\n"
                    "comment eigenbody voxel grid surface, metres\n"
                    f"element vertex {verts.shape[0]}\nproperty double x\nproperty double y\n"
                    f"property double z\nelement face {faces.shape[0]}\n"
                    "property list uchar int vertex_indices\nend_header\n"
                )
                fh.write(header.encode("ascii"))
                fh.write(verts.astype("<f8").tobytes())
                rec = np.empty(faces.shape[0], dtype=[("n", "u1"), ("v", "<i4", (3,))])
                rec["n"] = 3
                rec["v"] = faces
                fh.write(rec.tobytes())
        return path
