"""Particle frames for ParaView: ``particles/NNNNN.vtu`` and the ``particles.pvd`` collection.

Each frame is an unstructured grid of vertex cells, one per particle (fluid, wall and
dummy, told apart by the ``kind`` field), in VTK's XML format with the arrays appended
as raw binary, each compressed by zlib in blocks (the layout VTK's own writer uses:
header_type UInt64, a header of block count, block size, last block's size and each
block's compressed size before the blocks). Written here rather than by meshio, whose
base64 inline arrays at zlib's default level took 55 ms a frame of 20k particles
against 13 ms (docs/performance.md); meshio and ParaView read it. The collection
file is rewritten after every frame, each file written under a temporary name and moved
into place with ``os.replace``, so a run killed at any moment leaves a readable frame
set and a valid ``particles.pvd`` listing exactly the frames on disk.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
import zlib
from pathlib import Path

import numpy as np

FRAME_DIR = "particles"
PVD_NAME = "particles.pvd"
FRAME_DIGITS = 5


def frame_name(index: int) -> str:
    """Relative path of frame ``index``: particles/00012.vtu."""
    return f"{FRAME_DIR}/{index:0{FRAME_DIGITS}d}.vtu"


def particle_point_data(P) -> dict[str, np.ndarray]:
    """The point fields of a frame, from a ``Particles`` object."""
    n = P.n
    velocity = np.zeros((n, 3))
    velocity[:, 0] = P.u
    velocity[:, 1] = P.v
    return {
        "velocity": velocity,
        "pressure": np.ascontiguousarray(P.p, dtype=np.float64),
        "density": np.ascontiguousarray(P.rho, dtype=np.float64),
        "kind": np.ascontiguousarray(P.kind, dtype=np.int8),
        "free_surface": np.asarray(P.surface, dtype=np.int8),
        "porosity": np.ascontiguousarray(P.porosity, dtype=np.float64),
        "id": np.ascontiguousarray(P.ids, dtype=np.int64),
    }


VTK_VERTEX = 1
BLOCK_BYTES = 1 << 16  # uncompressed bytes per zlib block
ZLIB_LEVEL = 1  # level 6 (zlib's default) made a frame 0.3 % smaller and 4x slower
VTK_TYPES = {np.dtype(np.float64): "Float64", np.dtype(np.float32): "Float32",
             np.dtype(np.int64): "Int64", np.dtype(np.int32): "Int32",
             np.dtype(np.int8): "Int8", np.dtype(np.uint8): "UInt8"}


def compressed_array(a: np.ndarray) -> bytes:
    """An array as VTK's zlib-compressed appended data: the UInt64 header (number of
    blocks, block size, size of the last block, compressed size of each block), then
    the blocks."""
    raw = memoryview(np.ascontiguousarray(a).astype(a.dtype.newbyteorder("<"), copy=False)
                     ).cast("B")
    n = len(raw)
    blocks = [zlib.compress(raw[k:k + BLOCK_BYTES], ZLIB_LEVEL)
              for k in range(0, n, BLOCK_BYTES)]
    last = n - (len(blocks) - 1) * BLOCK_BYTES if blocks else 0
    head = np.array([len(blocks), BLOCK_BYTES, last] + [len(b) for b in blocks], "<u8")
    return head.tobytes() + b"".join(blocks)


def vtu_bytes(points: np.ndarray, point_data: dict[str, np.ndarray]) -> bytes:
    """A VTU file of vertex cells, one per point (``points`` n x 3), with these point
    fields (1-D, or n x k for a k-component field)."""
    n = points.shape[0]
    arrays = [("Points", None, points),
              ("Cells", "connectivity", np.arange(n, dtype=np.int64)),
              ("Cells", "offsets", np.arange(1, n + 1, dtype=np.int64)),
              ("Cells", "types", np.full(n, VTK_VERTEX, np.uint8))]
    arrays += [("PointData", name, a) for name, a in point_data.items()]
    tags = {"Points": [], "Cells": [], "PointData": []}
    blobs, offset = [], 0
    for section, name, a in arrays:
        blob = compressed_array(a)
        attrs = f'type="{VTK_TYPES[a.dtype]}"'
        if name is not None:
            attrs += f' Name="{name}"'
        if a.ndim == 2:
            attrs += f' NumberOfComponents="{a.shape[1]}"'
        tags[section].append(f'        <DataArray {attrs} format="appended" offset="{offset}"/>')
        blobs.append(blob)
        offset += len(blob)
    body = "".join(f"      <{s}>\n" + "\n".join(tags[s]) + f"\n      </{s}>\n"
                   for s in ("Points", "Cells", "PointData"))
    head = ('<?xml version="1.0"?>\n'
            '<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" '
            'header_type="UInt64" compressor="vtkZLibDataCompressor">\n'
            f'  <UnstructuredGrid>\n    <Piece NumberOfPoints="{n}" NumberOfCells="{n}">\n'
            + body + '    </Piece>\n  </UnstructuredGrid>\n'
            '  <AppendedData encoding="raw">\n   _')
    return head.encode() + b"".join(blobs) + b"\n  </AppendedData>\n</VTKFile>\n"


def write_vtu(path: str | Path, P) -> None:
    """One frame of particles ``P`` to ``path`` (atomically: temporary file + os.replace)."""
    path = Path(path)
    points = np.zeros((P.n, 3))
    points[:, 0] = P.x
    points[:, 1] = P.y
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(vtu_bytes(points, particle_point_data(P)))
    os.replace(tmp, path)


def pvd_text(frames: list[tuple[float, str]]) -> str:
    """ParaView collection XML listing (time, relative file) pairs."""
    root = ET.Element("VTKFile", type="Collection", version="0.1", byte_order="LittleEndian")
    coll = ET.SubElement(root, "Collection")
    for t, name in frames:
        ET.SubElement(coll, "DataSet", timestep=f"{float(t):.12g}", group="", part="0", file=name)
    ET.indent(root)
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def read_pvd(path: str | Path) -> list[tuple[float, str]]:
    """(time, relative file) pairs of a collection file, in file order."""
    root = ET.parse(path).getroot()
    return [(float(ds.get("timestep")), ds.get("file")) for ds in root.iter("DataSet")]


class FrameWriter:
    """Writes numbered particle frames under ``out_dir`` and keeps ``particles.pvd`` valid.

    With ``resume=True`` the frames already listed in an existing ``particles.pvd`` (and
    present on disk) are kept and numbering continues after them.
    """

    def __init__(self, out_dir: str | Path, resume: bool = False):
        self.out_dir = Path(out_dir)
        self.frame_dir = self.out_dir / FRAME_DIR
        self.pvd_path = self.out_dir / PVD_NAME
        self.frame_dir.mkdir(parents=True, exist_ok=True)
        self.frames: list[tuple[float, str]] = self.existing_frames() if resume else []

    def existing_frames(self) -> list[tuple[float, str]]:
        """Frames already written: (time, relative path) from particles.pvd whose files
        exist, sorted by time; empty when there is no (readable) collection file."""
        if not self.pvd_path.is_file():
            return []
        try:
            listed = read_pvd(self.pvd_path)
        except ET.ParseError:
            return []
        return sorted((t, f) for t, f in listed if (self.out_dir / f).is_file())

    @property
    def next_index(self) -> int:
        if not self.frames:
            return 0
        return max(int(Path(f).stem) for _, f in self.frames) + 1

    def write(self, t: float, P) -> Path:
        """Write frame for simulated time ``t`` and update the collection; returns its path."""
        name = frame_name(self.next_index)
        path = self.out_dir / name
        write_vtu(path, P)
        self.frames.append((float(t), name))
        self._write_pvd()
        return path

    def _write_pvd(self) -> None:
        tmp = self.pvd_path.with_name(self.pvd_path.name + ".tmp")
        tmp.write_text(pvd_text(self.frames), encoding="utf-8")
        os.replace(tmp, self.pvd_path)
