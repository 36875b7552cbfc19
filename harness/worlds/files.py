"""The OBJ files of rock visuals."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from harness.core.atomic import atomic_write_bytes


def obj_text(vertices: np.ndarray, faces: np.ndarray) -> str:
    """OBJ text of a closed triangle mesh: full-precision vertices, one outward normal per face
    (flat shading), 1-based faces `f v//n`. vertices (n, 3) [m], faces (m, 3) counter-clockwise."""
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    tri = vertices[faces]
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    lines = ["# harness rock hull"]
    lines += [f"v {x!r} {y!r} {z!r}" for x, y, z in vertices.tolist()]
    lines += [f"vn {x:.6f} {y:.6f} {z:.6f}" for x, y, z in normals.tolist()]
    lines += [f"f {a + 1}//{n + 1} {b + 1}//{n + 1} {c + 1}//{n + 1}" for n, (a, b, c) in enumerate(faces.tolist())]
    return "\n".join(lines) + "\n"


def write_obj(path: Path, vertices: np.ndarray, faces: np.ndarray) -> None:
    """Write the OBJ of a mesh atomically, unless a file of that name exists: the name carries a
    hash of the mesh (`rock_obj_path`) and every write is atomic, so an existing file is this
    mesh's OBJ, and concurrent builders of one world never replace a file a client is reading.
    (Formatting the text to compare it cost 5.8 s of an 11.8 s build of the 3150-rock pile.)"""
    if path.exists():
        return
    atomic_write_bytes(path, obj_text(vertices, faces).encode("ascii"))
