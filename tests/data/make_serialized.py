#!/usr/bin/env python3
"""Writes the Mitsuba "serialized" mesh fixtures of tests/data/scenes/assets (run from the repository
root; the files are committed, this says how they were made). Layout per mesh: uint16 0x041C,
uint16 version, then a zlib stream: uint32 flags, (v4) NUL-terminated name, uint64 vertex and
triangle counts, positions, normals, uvs, colours, uint32 indices; at the end of the file the
meshes' offsets (uint64 in v4, uint32 in v3) and their count (uint32)."""
import struct
import zlib
from pathlib import Path

HAS_NORMALS, HAS_UV, HAS_COLORS, FACE_NORMALS, SINGLE, DOUBLE = 0x1, 0x2, 0x8, 0x10, 0x1000, 0x2000


def mesh_bytes(version, name, pos, tris, normals=None, uvs=None, colors=None, double=False, face_normals=False):
    flags = (DOUBLE if double else SINGLE) | (HAS_NORMALS if normals else 0) | (HAS_UV if uvs else 0)
    flags |= (HAS_COLORS if colors else 0) | (FACE_NORMALS if face_normals else 0)
    r = "d" if double else "f"
    body = struct.pack("<I", flags)
    if version == 4:
        body += name.encode() + b"\0"
    body += struct.pack("<QQ", len(pos), len(tris))
    for arr in (pos, normals, uvs, colors):
        if arr:
            body += b"".join(struct.pack("<" + r * len(v), *v) for v in arr)
    body += b"".join(struct.pack("<3I", *t) for t in tris)
    return struct.pack("<HH", 0x041C, version) + zlib.compress(body)


def write(path, version, meshes):
    out, offsets = b"", []
    for m in meshes:
        offsets.append(len(out))
        out += mesh_bytes(version, **m)
    out += b"".join(struct.pack("<Q" if version == 4 else "<I", o) for o in offsets) + struct.pack("<I", len(meshes))
    Path(path).write_bytes(out)


quad = dict(name="quad", pos=[(0, 0, 0), (2, 0, 0), (2, 1, 0), (0, 1, 0)], tris=[(0, 1, 2), (0, 2, 3)],
            normals=[(0, 0, 1)] * 4, uvs=[(0, 0), (1, 0), (1, 1), (0, 1)], colors=[(1, 0, 0)] * 4)
tetra = dict(name="tetra", pos=[(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)], tris=[(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)],
             double=True)
if __name__ == "__main__":
    d = Path("tests/data/scenes/assets")
    write(d / "two_meshes_v4.serialized", 4, [quad, tetra])
    write(d / "two_meshes_v3.serialized", 3, [dict(quad, face_normals=True, normals=[(0, 0.6, 0.8)] * 4), tetra])

    # Bad files (tests/data/bad): a triangle beyond the vertices, a stream cut short, counts the
    # file cannot hold, NaN positions.
    b = Path("tests/data/bad")
    write(b / "bad_index.serialized", 4, [dict(tetra, tris=[(0, 1, 9)])])
    whole = mesh_bytes(4, **quad)
    cut = whole[: len(whole) - 12]
    Path(b / "truncated.serialized").write_bytes(cut + struct.pack("<QI", 0, 1))
    huge = struct.pack("<HH", 0x041C, 4) + zlib.compress(struct.pack("<I", SINGLE) + b"big\0" + struct.pack("<QQ", 10**11, 10**11))
    Path(b / "huge_count.serialized").write_bytes(huge + struct.pack("<QI", 0, 1))
    write(b / "nan_vertex.serialized", 3, [dict(tetra, pos=[(0, 0, 0), (1, float("nan"), 0), (0, 1, 0), (0, 0, 1)])])
    # A valid mesh whose table entry says it starts at 2^64 - 3: offset + 4 wrapped past the
    # end check, and the header was read 3 bytes before the file's buffer.
    Path(b / "offset_wrap.serialized").write_bytes(mesh_bytes(4, **quad) + struct.pack("<QI", 2**64 - 3, 1))
