"""Independent readers of what `synth export --format stl|step` writes, for the tests: binary STL parsed with numpy
(watertightness by edge counting, volume by the divergence theorem), bore axes from the STEP's cylindrical faces,
the phalanges' joints by forward kinematics from the design's lengths alone."""
import math
import struct

import numpy as np


def read_stl(path) -> np.ndarray:
    """The triangles (m, 3, 3) [mm] of a binary STL."""
    data = path.read_bytes()
    (count,) = struct.unpack_from("<I", data, 80)
    assert len(data) == 84 + 50 * count, f"{path.name}: not a binary STL of {count} triangles"
    rec = np.frombuffer(data, dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]), count=count,
                        offset=84)
    return rec["v"].astype(float)


def edge_defects(tris: np.ndarray) -> int:
    """Directed edges that do not have exactly one partner running the other way (0: closed and consistently
    oriented, every edge shared by exactly two triangles)."""
    flat = tris.reshape(-1, 3)
    _, idx = np.unique(flat, axis=0, return_inverse=True)
    idx = idx.reshape(-1, 3)
    edges = np.concatenate([idx[:, [0, 1]], idx[:, [1, 2]], idx[:, [2, 0]]])
    count = {}
    for a, b in map(tuple, edges):
        count[(a, b)] = count.get((a, b), 0) + 1
    return sum(1 for (a, b), k in count.items() if k != 1 or count.get((b, a), 0) != 1)


def stl_volume(tris: np.ndarray) -> float:
    """The enclosed volume [mm³] (positive for outward normals)."""
    return float(np.einsum("ij,ij->i", tris[:, 0], np.cross(tris[:, 1], tris[:, 2])).sum() / 6)


def joints(lengths, theta) -> list[np.ndarray]:
    """Joint i (1..n) of a finger at θ (θ1 first) [m], the base at the origin, by plain forward kinematics."""
    out, p, phi = [], np.zeros(2), 0.0
    for li, th in zip(lengths, theta):
        out.append(p.copy())
        phi += th
        p = p + li * np.array([math.cos(phi), math.sin(phi)])
    return out


def bores(solid, radius_mm: float, tol: float = 1e-4) -> list[np.ndarray]:
    """The distinct axes (x, y) [m] of the z-parallel cylindrical faces of ``radius_mm`` on a build123d solid (mm)."""
    import build123d as bd

    out = []
    for f in solid.faces():
        if f.geom_type != bd.GeomType.CYLINDER or abs(f.radius - radius_mm) > tol:
            continue
        ax = f.axis_of_rotation
        if abs(abs(ax.direction.Z) - 1) > 1e-9:
            continue
        p = np.array([ax.position.X, ax.position.Y]) / 1e3
        if all(np.hypot(*(p - q)) > 1e-7 for q in out):
            out.append(p)
    return out


def near(p, candidates, tol: float = 1e-5) -> bool:
    """p lies within tol [m] of one of the candidates."""
    return any(np.hypot(*(np.asarray(p) - np.asarray(q))) <= tol for q in candidates)
