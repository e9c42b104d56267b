#!/usr/bin/env python3
"""Writes the validation datasets of issue #4 under datasets/<name>/ and, with --render, renders
their views with Mitsuba 3.

    .venv/bin/python tools/datasets/make_datasets.py [--only NAME]... [--render] [--spp N]
                     [--coverage] [--noise-views K] [--threads T] [--example]

Every dataset folder gets
  truth.xml   the scene with the TRUE reflectances / textures (what the views are rendered from),
  scene.xml   the same scene for `delight recover`: identical geometry, emitters, sensors and shape
              ids; every non-emitting diffuse reflectance replaced by rgb 0.5 (emitter shapes keep
              their BSDF: it is known, not recovered),
  meshes/     OBJ files written here (Cornell box coordinates typed in from the published
              measurements, via examples/cornell-box/make_scene.py; tori and rooms generated),
  textures/   8-bit sRGB PNG pictures drawn by this script (procedural; nothing downloaded),
  views/      <sensor id>.exr, half-float RGB, rendered by Mitsuba 3 (scalar_rgb) from truth.xml
              (only with --render),
  render.json spp, seconds per view, measured noise (with --render),
  coverage.json  which share of every face / shape the sensors see (with --coverage),
  README.md   what the scene is, spp, noise, coverage, how to regenerate.

Deterministic: no randomness except numpy generators with fixed seeds; Mitsuba renders with seed 0
(and seed 1 for the noise estimate of the first --noise-views views).

--example renders the bundled example examples/cornell-box/scene.xml the same way into
examples/cornell-box/views/ (with -D max_depth=-1, i.e. full global illumination).
"""
import argparse
import importlib.util
import json
import math
import struct
import sys
import time
import zlib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
DATASETS = ROOT / "datasets"
EXAMPLE = ROOT / "examples" / "cornell-box"
DEFAULT_SPP = 100      # multijitter wants n = a x b near a square: 100 = 10 x 10
RES = 256
NOISE_VIEWS = 2


def _load(path: Path, name: str):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


CB = _load(EXAMPLE / "make_scene.py", "cornell_make_scene")   # QUADS, SENSORS, REFLECTANCE, RADIANCE
MR = _load(ROOT / "tools" / "mitsuba_render.py", "mitsuba_render")  # sensor_name, parse_defines

# --------------------------------------------------------------------------------------------
# small vector helpers
# --------------------------------------------------------------------------------------------


def sub(a, b):
    return tuple(x - y for x, y in zip(a, b))


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def norm(a):
    n = math.sqrt(sum(x * x for x in a))
    return tuple(x / n for x in a)


def fmt(v):
    return ", ".join(f"{c:g}" for c in v)


# --------------------------------------------------------------------------------------------
# pictures: numpy float arrays (H, W, 3) of sRGB-encoded values in [0, 1], written as 8-bit PNG
# --------------------------------------------------------------------------------------------


def write_png(path: Path, img):
    a = np.clip(np.rint(np.asarray(img, dtype=np.float64) * 255.0), 0, 255).astype(np.uint8)
    h, w, _ = a.shape
    raw = b"".join(b"\x00" + a[y].tobytes() for y in range(h))

    def chunk(tag, data):
        c = struct.pack(">I", len(data)) + tag + data
        return c + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)
    png = (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
           + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))
    path.write_bytes(png)


def grid(n):
    """Pixel-centre coordinates x (column), y (row, 0 = top) in [0, 1]."""
    c = (np.arange(n) + 0.5) / n
    return np.meshgrid(c, c)


def smoothmask(d, width):
    """1 inside (d < 0), 0 outside, a linear ramp of `width` across the border (anti-aliased)."""
    return np.clip(0.5 - d / width, 0.0, 1.0)


def blend(img, d, colour, width):
    a = smoothmask(d, width)[..., None]
    img[:] = img * (1 - a) + np.asarray(colour) * a


def ellipse_d(x, y, cx, cy, rx, ry, angle=0.0):
    c, s = math.cos(angle), math.sin(angle)
    u = ((x - cx) * c + (y - cy) * s) / rx
    v = (-(x - cx) * s + (y - cy) * c) / ry
    return (np.sqrt(u * u + v * v) - 1.0) * min(rx, ry)


def butterfly_picture(n=512):
    """Right wall of cbox-picture: a drawn butterfly over diagonal stripes and a gradient."""
    x, y = grid(n)
    aa = 1.5 / n
    img = np.zeros((n, n, 3))
    # background: vertical green-to-teal gradient with thin pale diagonal stripes
    top, bottom = np.array([0.45, 0.75, 0.55]), np.array([0.20, 0.50, 0.55])
    img[:] = top * (1 - y[..., None]) + bottom * y[..., None]
    stripe = (np.sin((x + y) * 2 * math.pi * 14) > 0.6)
    img[stripe] = img[stripe] * 0.7 + 0.3 * np.array([0.92, 0.92, 0.80])
    # wings: four rotated ellipses (upper wings larger), a dark border ring, a radial gradient
    cx, cy = 0.5, 0.52
    wings = [(-0.17, -0.12, 0.20, 0.13, 0.6), (0.17, -0.12, 0.20, 0.13, -0.6),
             (-0.12, 0.13, 0.14, 0.09, -0.7), (0.12, 0.13, 0.14, 0.09, 0.7)]
    d_all = np.full_like(x, 1e9)
    for ox, oy, rx, ry, ang in wings:
        d_all = np.minimum(d_all, ellipse_d(x, y, cx + ox, cy + oy, rx, ry, ang))
    r = np.sqrt((x - cx) ** 2 + (y - cy) ** 2)
    inner = np.stack([0.95 - 0.2 * r / 0.35, 0.65 - 1.2 * r, 0.10 + 0.0 * r], -1).clip(0, 1)
    blend(img, d_all, (0.08, 0.05, 0.04), aa)                  # black border
    a = smoothmask(d_all + 0.018, aa)[..., None]                # inner, 0.018 inside
    img[:] = img * (1 - a) + inner * a
    # eyespots and white dots
    for sx in (-1, 1):
        blend(img, ellipse_d(x, y, cx + sx * 0.20, cy - 0.15, 0.045, 0.045), (0.10, 0.10, 0.35), aa)
        blend(img, ellipse_d(x, y, cx + sx * 0.20, cy - 0.15, 0.022, 0.022), (0.95, 0.90, 0.30), aa)
        for k in range(5):
            t = 0.3 + k * 0.28
            px, py = cx + sx * (0.10 + 0.25 * math.cos(t)), cy - 0.04 - 0.21 * math.sin(t)
            blend(img, ellipse_d(x, y, px, py, 0.010, 0.010), (0.95, 0.95, 0.92), aa)
    # body and antennae
    blend(img, ellipse_d(x, y, cx, cy, 0.022, 0.16), (0.12, 0.08, 0.06), aa)
    blend(img, ellipse_d(x, y, cx, cy - 0.18, 0.025, 0.025), (0.12, 0.08, 0.06), aa)
    for sx in (-1, 1):
        t = np.clip(((x - cx) * sx) / 0.12, 0, 1)
        ya = cy - 0.19 - 0.16 * t + 0.06 * t * t
        d = np.where(((x - cx) * sx >= 0) & ((x - cx) * sx <= 0.12), np.abs(y - ya) - 0.004, 1.0)
        blend(img, d, (0.12, 0.08, 0.06), aa)
        blend(img, ellipse_d(x, y, cx + sx * 0.12, cy - 0.29, 0.012, 0.012), (0.12, 0.08, 0.06), aa)
    return img


def church_picture(n=512):
    """Back wall of cbox-colour-light: a church on a hill under a sky, drawn from shapes."""
    x, y = grid(n)
    aa = 1.5 / n
    img = np.zeros((n, n, 3))
    sky_top, sky_low = np.array([0.30, 0.50, 0.85]), np.array([0.90, 0.85, 0.65])
    t = np.clip(y / 0.65, 0, 1)[..., None]
    img[:] = sky_top * (1 - t) + sky_low * t
    blend(img, ellipse_d(x, y, 0.82, 0.17, 0.07, 0.07), (0.98, 0.90, 0.40), aa)       # sun
    for cxk, cyk, rk in ((0.20, 0.16, 0.05), (0.26, 0.14, 0.06), (0.32, 0.17, 0.045)):  # cloud
        blend(img, ellipse_d(x, y, cxk, cyk, rk * 1.3, rk), (0.95, 0.95, 0.95), aa)
    hill = y - (0.66 + 0.05 * np.cos((x - 0.5) * 5.0))
    g = np.stack([0.25 + 0.15 * y, 0.55 - 0.2 * (y - 0.6), 0.20 + 0.0 * y], -1)
    a = smoothmask(-hill, aa)[..., None]
    img[:] = img * (1 - a) + g * a
    # church body, roof, tower, spire, cross
    box = lambda x0, y0, x1, y1: np.maximum(np.maximum(x0 - x, x - x1), np.maximum(y0 - y, y - y1))  # noqa: E731
    blend(img, box(0.30, 0.42, 0.66, 0.70), (0.92, 0.88, 0.80), aa)
    blend(img, np.maximum(np.abs(x - 0.48) * 0.55 - (y - 0.30) * 0.75, y - 0.425), (0.60, 0.15, 0.12), aa)  # roof
    blend(img, box(0.60, 0.25, 0.72, 0.70), (0.88, 0.84, 0.76), aa)                  # tower
    blend(img, np.maximum(np.abs(x - 0.66) * 1.0 - (y - 0.08) * 0.35, y - 0.255), (0.35, 0.30, 0.40), aa)
    blend(img, box(0.655, 0.03, 0.665, 0.09), (0.85, 0.70, 0.20), aa)
    blend(img, box(0.640, 0.045, 0.680, 0.055), (0.85, 0.70, 0.20), aa)
    for wx in (0.36, 0.45, 0.54):                                                     # arched windows
        blend(img, np.minimum(box(wx - 0.025, 0.50, wx + 0.025, 0.60),
                              ellipse_d(x, y, wx, 0.50, 0.025, 0.025)), (0.15, 0.20, 0.45), aa)
    blend(img, np.minimum(box(0.645, 0.36, 0.675, 0.42), ellipse_d(x, y, 0.66, 0.36, 0.015, 0.015)),
          (0.15, 0.20, 0.45), aa)
    blend(img, np.minimum(box(0.63, 0.60, 0.69, 0.70), ellipse_d(x, y, 0.66, 0.60, 0.03, 0.03)),
          (0.35, 0.20, 0.10), aa)                                                     # door
    blend(img, ellipse_d(x, y, 0.66, 0.31, 0.03, 0.03), (0.95, 0.95, 0.90), aa)       # clock
    for tx, ts in ((0.12, 0.08), (0.20, 0.06), (0.85, 0.07)):                          # trees
        blend(img, box(tx - 0.008, 0.62, tx + 0.008, 0.74), (0.35, 0.22, 0.12), aa)
        blend(img, ellipse_d(x, y, tx, 0.62 - ts * 0.6, ts * 0.7, ts), (0.15, 0.40, 0.15), aa)
    path = np.abs(x - 0.66 - (y - 0.70) * 0.8) - 0.02 - (y - 0.70) * 0.15
    blend(img, np.maximum(path, 0.70 - y), (0.80, 0.72, 0.55), aa)
    return img


def floor_tiles_picture(n=512):
    """Floor of cbox-colour-light: checker tiles, a rosette of rings and a radial gradient."""
    x, y = grid(n)
    aa = 1.5 / n
    c1, c2 = np.array([0.85, 0.80, 0.70]), np.array([0.55, 0.35, 0.30])
    chk = ((np.floor(x * 8) + np.floor(y * 8)) % 2 == 0)[..., None]
    img = np.where(chk, c1, c2) * 1.0
    r = np.sqrt((x - 0.5) ** 2 + (y - 0.5) ** 2)
    rings = np.sin(r * 2 * math.pi * 10) > 0.2
    mask = r < 0.30
    col = np.stack([0.30 + 0.6 * r / 0.3, 0.55 - 0.3 * r / 0.3, 0.75 - 0.5 * r / 0.3], -1)
    img[mask & rings] = col[mask & rings]
    ang = np.arctan2(y - 0.5, x - 0.5)
    petals = r - (0.08 + 0.04 * np.cos(6 * ang))
    blend(img, petals, (0.90, 0.75, 0.25), aa)
    blend(img, r - 0.03, (0.65, 0.10, 0.10), aa)
    border = np.minimum(np.minimum(x, 1 - x), np.minimum(y, 1 - y))
    blend(img, border - 0.03, (0.25, 0.30, 0.45), aa)
    return img


def planks_picture(n=512):
    """Room floor: wooden planks with procedural grain (fixed seed)."""
    rng = np.random.default_rng(4)
    x, y = grid(n)
    nplank = 10
    k = np.floor(y * nplank).astype(int)
    shade = rng.uniform(0.8, 1.1, nplank)
    offset = rng.uniform(0, 1, nplank)
    base = np.array([0.62, 0.42, 0.25])
    grain = 0.08 * np.sin((x * 3 + offset[k]) * 2 * math.pi * 6 + 3 * np.sin(y * 40 + offset[k] * 6))
    img = base * (shade[k][..., None] + grain[..., None])
    seam = np.abs(y * nplank - np.rint(y * nplank)) < 0.04
    img[seam] = [0.25, 0.17, 0.10]
    xs = (x + offset[k] * 0.5) % 0.5
    img[(xs < 0.006) & ~seam] = [0.30, 0.20, 0.12]
    return img.clip(0, 1)


def wall_gradient_picture(n=256):
    """Room back wall: horizontal colour gradient with a wave band."""
    x, y = grid(n)
    left, right = np.array([0.85, 0.75, 0.55]), np.array([0.55, 0.70, 0.85])
    img = left * (1 - x[..., None]) + right * x[..., None]
    band = np.abs(y - 0.45 - 0.06 * np.sin(x * 2 * math.pi * 3)) < 0.05
    img[band] = img[band] * 0.55 + 0.45 * np.array([0.75, 0.25, 0.30])
    return img


def sphere_stripes_picture(n=256):
    """Sphere (uv = (phi / 2pi, theta / pi)): meridian stripes and a latitude gradient."""
    x, y = grid(n)
    a, b = np.array([0.90, 0.85, 0.30]), np.array([0.20, 0.35, 0.75])
    m = (np.floor(x * 12) % 2 == 0)[..., None]
    img = np.where(m, a, b) * (0.6 + 0.4 * np.sin(y * math.pi))[..., None]
    img[np.abs(y - 0.5) < 0.03] = [0.85, 0.20, 0.15]
    return img


def checker_picture(n=256, nu=16, nv=6):
    x, y = grid(n)
    m = ((np.floor(x * nu) + np.floor(y * nv)) % 2 == 0)[..., None]
    return np.where(m, np.array([0.85, 0.85, 0.80]), np.array([0.70, 0.25, 0.20])) * 1.0


# --------------------------------------------------------------------------------------------
# meshes
# --------------------------------------------------------------------------------------------


class Mesh:
    """Triangle soup kept as quads or triangles with optional per-corner uv."""

    def __init__(self, name):
        self.name = name
        self.v, self.vt, self.faces = [], [], []   # faces: list of lists of (vi, ti or None)

    def add_face(self, pts, uvs=None):
        f = []
        for k, p in enumerate(pts):
            self.v.append(tuple(float(c) for c in p))
            if uvs is not None:
                self.vt.append(tuple(float(c) for c in uvs[k]))
                f.append((len(self.v), len(self.vt)))
            else:
                f.append((len(self.v), None))
        self.faces.append(f)

    def write(self, path: Path, comment: str):
        lines = [f"# {self.name}: {comment}", "# written by tools/datasets/make_datasets.py"]
        lines += [f"v {x:.6g} {y:.6g} {z:.6g}" for x, y, z in self.v]
        lines += [f"vt {u:.6g} {v:.6g}" for u, v in self.vt]
        for f in self.faces:
            lines.append("f " + " ".join(f"{vi}/{ti}" if ti else f"{vi}" for vi, ti in f))
        path.write_text("\n".join(lines) + "\n")

    def triangles(self):
        """(T, 3, 3) array, fan-triangulated like Mitsuba's OBJ loader; face index per triangle."""
        tris, fid = [], []
        for i, f in enumerate(self.faces):
            p = [self.v[vi - 1] for vi, _ in f]
            for k in range(1, len(p) - 1):
                tris.append((p[0], p[k], p[k + 1]))
                fid.append(i)
        return np.array(tris, dtype=np.float64), np.array(fid)


def cornell_uv(name, p):
    """Planar uv of a Cornell wall point, so that a picture appears upright seen from inside."""
    x, y, z = p
    if name == "back":
        return ((556.0 - x) / 556.0, y / 548.8)
    if name == "right_wall":      # green, x = 0
        return ((559.2 - z) / 559.2, y / 548.8)
    if name == "left_wall":       # red, x ~ 556
        return (z / 559.2, y / 548.8)
    if name == "floor":
        return ((556.0 - x) / 556.0, z / 559.2)
    if name == "ceiling":
        return ((556.0 - x) / 556.0, 1.0 - z / 559.2)
    return None


def cornell_meshes(light_y=None):
    meshes = {}
    for name, (quads, _, kind) in CB.QUADS.items():
        if name == "light" and light_y is not None:
            quads = [[(x, light_y, z) for x, _, z in q] for q in quads]
        CB.check_orientation(name, quads, kind)
        m = Mesh(name)
        for q in quads:
            uvs = [cornell_uv(name, p) for p in q]
            m.add_face(q, None if uvs[0] is None else uvs)
        meshes[name] = m
    return meshes


def box_mesh(name, lo, hi, bottom=False):
    """Axis-aligned block, faces pointing outwards (no bottom unless asked)."""
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    m = Mesh(name)
    m.add_face([(x0, y1, z0), (x0, y1, z1), (x1, y1, z1), (x1, y1, z0)])   # top +y
    m.add_face([(x1, y0, z0), (x1, y1, z0), (x1, y1, z1), (x1, y0, z1)])   # +x
    m.add_face([(x0, y0, z1), (x0, y1, z1), (x0, y1, z0), (x0, y0, z0)])   # -x
    m.add_face([(x1, y0, z1), (x1, y1, z1), (x0, y1, z1), (x0, y0, z1)])   # +z
    m.add_face([(x0, y0, z0), (x0, y1, z0), (x1, y1, z0), (x1, y0, z0)])   # -z
    if bottom:
        m.add_face([(x0, y0, z0), (x1, y0, z0), (x1, y0, z1), (x0, y0, z1)])
    return m


def room_meshes(size):
    """Six inward-facing quads of a room [0, X] x [0, Y] x [0, Z] with planar uvs."""
    X, Y, Z = size
    walls = {
        "floor": ([(X, 0, 0), (0, 0, 0), (0, 0, Z), (X, 0, Z)], lambda p: (p[0] / X, 1 - p[2] / Z)),
        "ceiling": ([(X, Y, 0), (X, Y, Z), (0, Y, Z), (0, Y, 0)], lambda p: (p[0] / X, p[2] / Z)),
        "back_wall": ([(X, 0, Z), (0, 0, Z), (0, Y, Z), (X, Y, Z)], lambda p: (p[0] / X, p[1] / Y)),
        "front_wall": ([(0, 0, 0), (X, 0, 0), (X, Y, 0), (0, Y, 0)], lambda p: (1 - p[0] / X, p[1] / Y)),
        "left_wall": ([(0, 0, Z), (0, 0, 0), (0, Y, 0), (0, Y, Z)], lambda p: (1 - p[2] / Z, p[1] / Y)),
        "right_wall": ([(X, 0, 0), (X, 0, Z), (X, Y, Z), (X, Y, 0)], lambda p: (p[2] / Z, p[1] / Y)),
    }
    centre = (X / 2, Y / 2, Z / 2)
    out = {}
    for name, (q, uvf) in walls.items():
        n = cross(sub(q[1], q[0]), sub(q[2], q[0]))
        mid = tuple(sum(c) / 4 for c in zip(*q))
        assert sum(a * b for a, b in zip(n, sub(centre, mid))) > 0, name
        m = Mesh(name)
        m.add_face(q, [uvf(p) for p in q])
        out[name] = m
    return out


def torus_mesh(name, centre, R, r, nu=48, nv=24):
    """Torus around the +y axis lying on a plane; uv = (angle around y, angle around the tube)."""
    cx, cy, cz = centre

    def P(i, j):
        a, b = 2 * math.pi * i / nu, 2 * math.pi * j / nv
        rr = R + r * math.cos(b)
        return (cx + rr * math.cos(a), cy + r * math.sin(b), cz - rr * math.sin(a))
    m = Mesh(name)
    for i in range(nu):
        for j in range(nv):
            # counter-clockwise seen from outside: normal points away from the tube's axis
            pts = [P(i, j), P(i + 1, j), P(i + 1, j + 1), P(i, j + 1)]
            uvs = [(i / nu, j / nv), ((i + 1) / nu, j / nv), ((i + 1) / nu, (j + 1) / nv), (i / nu, (j + 1) / nv)]
            m.add_face(pts, uvs)
    # check the orientation of one face
    tri = [P(0, 0), P(1, 0), P(1, 1)]
    n = cross(sub(tri[1], tri[0]), sub(tri[2], tri[0]))
    assert n[0] > 0, "torus faces point inwards"
    return m


# --------------------------------------------------------------------------------------------
# dataset description
# --------------------------------------------------------------------------------------------


class Dataset:
    def __init__(self, name, title, about):
        self.name, self.title, self.about = name, title, about
        self.meshes = {}     # id -> Mesh
        self.shapes = []     # dicts: id, kind (obj|sphere), bsdf (rgb tuple or texture file), emitter
        self.emitters = []   # xml snippets of point / spot emitters
        self.sensors = []    # (id, origin, target, up, fov)
        self.textures = {}   # file name -> image
        self.spp = DEFAULT_SPP
        self.unseen_expected = ""
        self.unseen_faces = set()   # "shape/face" left unseen on purpose (not counted by the verdict)

    def obj(self, mesh, reflectance, emitter=None):
        self.meshes[mesh.name] = mesh
        self.shapes.append(dict(id=mesh.name, kind="obj", refl=reflectance, emitter=emitter))

    def sphere(self, sid, centre, radius, reflectance):
        self.shapes.append(dict(id=sid, kind="sphere", refl=reflectance, emitter=None,
                                centre=centre, radius=radius))

    def texture(self, fname, img):
        self.textures[fname] = img
        return f"textures/{fname}"


def bsdf_xml(refl, ind):
    if isinstance(refl, str):
        return (f'{ind}<bsdf type="diffuse">\n'
                f'{ind}    <texture type="bitmap" name="reflectance">\n'
                f'{ind}        <string name="filename" value="{refl}"/>\n'
                f'{ind}        <string name="wrap_mode" value="clamp"/>\n'
                f'{ind}    </texture>\n{ind}</bsdf>')
    return f'{ind}<bsdf type="diffuse"><rgb name="reflectance" value="{fmt(refl)}"/></bsdf>'


def sensor_xml(sid, origin, target, up, fov, extra=""):
    return f"""    <sensor type="perspective" id="{sid}">
        <float name="fov" value="{fov:g}"/>{extra}
        <transform name="to_world"><lookat origin="{fmt(origin)}" target="{fmt(target)}" up="{fmt(up)}"/></transform>
        <sampler type="multijitter"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
            <string name="pixel_format" value="rgb"/>
        </film>
    </sensor>"""


def scene_xml(ds: Dataset, truth: bool):
    what = ("the TRUE reflectances and textures (the views are rendered from this file)" if truth else
            "reflectances unknown: every non-emitting diffuse reflectance is a placeholder rgb 0.5")
    out = ['<?xml version="1.0" encoding="utf-8"?>',
           f"<!-- {ds.name}: {ds.title}; {what}.",
           "     Written by tools/datasets/make_datasets.py (edit that script, not this file). -->",
           '<scene version="3.0.0">',
           f'    <default name="spp" value="{ds.spp}"/>',
           f'    <default name="res" value="{RES}"/>',
           '    <default name="max_depth" value="-1"/>',
           "",
           '    <integrator type="path"><integer name="max_depth" value="$max_depth"/></integrator>',
           ""]
    out += [sensor_xml(*s) for s in ds.sensors]
    out.append("")
    out += ds.emitters
    if ds.emitters:
        out.append("")
    for s in ds.shapes:
        refl = s["refl"] if (truth or s["emitter"]) else (0.5, 0.5, 0.5)
        if s["kind"] == "obj":
            lines = [f'    <shape type="obj" id="{s["id"]}">',
                     f'        <string name="filename" value="meshes/{s["id"]}.obj"/>',
                     '        <boolean name="face_normals" value="true"/>']
        else:
            lines = [f'    <shape type="sphere" id="{s["id"]}">',
                     f'        <point name="center" value="{fmt(s["centre"])}"/>',
                     f'        <float name="radius" value="{s["radius"]:g}"/>']
        lines.append(bsdf_xml(refl, "        "))
        if s["emitter"]:
            lines.append(f'        <emitter type="area"><rgb name="radiance" value="{fmt(s["emitter"])}"/></emitter>')
        out += lines + ["    </shape>"]
    out.append("</scene>")
    return "\n".join(out) + "\n"


def parse_rgb(s):
    return tuple(float(c) for c in s.split(","))


CB_REFL = {k: parse_rgb(v) for k, v in CB.REFLECTANCE.items()}
CB_RADIANCE = parse_rgb(CB.RADIANCE)
# Mitsuba 3's scenes/cbox/fragments/bsdfs-rgb.xml (values typed in)
MI_REFL = {"white": (0.885809, 0.698859, 0.666422), "red": (0.570068, 0.0430135, 0.0443706),
           "green": (0.105421, 0.37798, 0.076425), "light": (0.936461, 0.740433, 0.705267),
           "box": (0.45, 0.30, 0.90)}
# the example's fourteen placements (fewer leave block sides seen by fewer than three sensors)
BOX_VIEWS = [s[0] for s in CB.SENSORS]


def box_sensors(names=BOX_VIEWS):
    by = {s[0]: s for s in CB.SENSORS}
    return [by[n] for n in names]


def make_cbox():
    ds = Dataset("cbox", "the Cornell box as Mitsuba 3 ships it (scenes/cbox/cbox-rgb.xml)",
                 "Mitsuba 3's `cbox-rgb.xml` re-created from the published Cornell box coordinates: "
                 "walls white / red / green and both blocks with the reflectances of Mitsuba's "
                 "`fragments/bsdfs-rgb.xml` (the blocks use its `box` BSDF, rgb 0.45, 0.30, 0.90), "
                 "the luminaire 0.5 below the ceiling with radiance (18.387, 10.9873, 2.75357).")
    m = cornell_meshes()
    colour = {"floor": "white", "ceiling": "white", "back": "white", "left_wall": "red",
              "right_wall": "green", "short_box": "box", "tall_box": "box"}
    for name, c in colour.items():
        ds.obj(m[name], MI_REFL[c])
    ds.obj(m["light"], MI_REFL["light"], emitter=CB_RADIANCE)
    ds.sensors = box_sensors()
    # Mitsuba's own camera (fragments/base.xml: fov 39.3077 on the smaller axis = x for a square film)
    ds.sensors.append(("view_mitsuba", (278, 273, -800), (278, 273, -799), (0, 1, 0), 39.3077))
    ds.unseen_expected = "the floor under the two blocks (the blocks have no bottoms)"
    return ds


def make_blue_ceiling():
    ds = Dataset("cbox-blue-ceiling", "Cornell box with a blue ceiling lit only indirectly",
                 "The Cornell box of the example (white 0.73, red, green) with a blue ceiling "
                 "(0.10, 0.15, 0.65). The luminaire (the measured 130 x 105 opening) hangs 128.8 below "
                 "the ceiling at y = 420 and emits downwards only, so no direct light reaches the "
                 "ceiling (as the paper's Table 3). The luminaire's back (upper) side is a one-sided "
                 "diffuse surface: black from above.")
    m = cornell_meshes(light_y=420.0)
    colour = {"floor": "white", "ceiling": (0.10, 0.15, 0.65), "back": "white", "left_wall": "red",
              "right_wall": "green", "short_box": "white", "tall_box": "white"}
    for name, c in colour.items():
        ds.obj(m[name], CB_REFL[c] if isinstance(c, str) else c)
    ds.obj(m["light"], CB_REFL["light"], emitter=CB_RADIANCE)
    ds.sensors = box_sensors()
    ds.unseen_expected = "the floor under the two blocks"
    return ds


def make_picture():
    ds = Dataset("cbox-picture", "Cornell box with a picture (a drawn butterfly) on the right wall",
                 "The Cornell box of the example (white 0.73, red) whose right (x = 0) wall carries "
                 "`textures/butterfly.png` (512², drawn by this script: a butterfly of rotated "
                 "ellipses with eyespots and antennae over a green-teal gradient with diagonal "
                 "stripes). Warm light (18.387, 10.9873, 2.75357).")
    m = cornell_meshes()
    tex = ds.texture("butterfly.png", butterfly_picture())
    colour = {"floor": "white", "ceiling": "white", "back": "white", "left_wall": "red",
              "right_wall": tex, "short_box": "white", "tall_box": "white"}
    for name, c in colour.items():
        ds.obj(m[name], CB_REFL[c] if c in CB_REFL else c)
    ds.obj(m["light"], CB_REFL["light"], emitter=CB_RADIANCE)
    ds.sensors = box_sensors()
    ds.unseen_expected = "the floor under the two blocks"
    return ds


COLOUR_LIGHT = (8.0, 14.0, 22.0)


def make_colour_light():
    ds = Dataset("cbox-colour-light", "Cornell box, colour picture on the back wall, a coloured light",
                 "The Cornell box of the example with `textures/church.png` (512², drawn: sky, sun, "
                 "cloud, hill, a church with tower, windows, trees) on the back wall and "
                 "`textures/tiles.png` (512²: checker tiles, a ring rosette, a border) on the floor, "
                 f"under a blue-cyan light of radiance {COLOUR_LIGHT}. Walls red / green, rest white 0.73.")
    m = cornell_meshes()
    back = ds.texture("church.png", church_picture())
    floor = ds.texture("tiles.png", floor_tiles_picture())
    colour = {"floor": floor, "ceiling": "white", "back": back, "left_wall": "red",
              "right_wall": "green", "short_box": "white", "tall_box": "white"}
    for name, c in colour.items():
        ds.obj(m[name], CB_REFL[c] if c in CB_REFL else c)
    ds.obj(m["light"], CB_REFL["light"], emitter=COLOUR_LIGHT)
    ds.sensors = box_sensors()
    ds.unseen_expected = "the floor (and its tiles picture) under the two blocks"
    return ds


ROOM = (5.0, 2.8, 4.0)


def make_room():
    ds = Dataset("room-lights", "a room lit by a point light, a spot light and a small area light",
                 "A 5 x 2.8 x 4 m room (units: metres; y up) with a planked floor texture and a "
                 "gradient picture on the back wall, a textured sphere (Mitsuba `sphere`, uv = "
                 "(phi/2pi, theta/pi)), a checkered torus lying on the floor (OBJ mesh, 48 x 24 quads) "
                 "and a cabinet standing 2 cm from the left wall. Lights: an isotropic point light, "
                 "a spot light aimed at the torus, a 0.5 x 0.5 m area light under the ceiling.")
    X, Y, Z = ROOM
    walls = room_meshes(ROOM)
    ds.obj(walls["floor"], ds.texture("planks.png", planks_picture()))
    ds.obj(walls["ceiling"], (0.80, 0.80, 0.78))
    ds.obj(walls["back_wall"], ds.texture("wall_gradient.png", wall_gradient_picture()))
    ds.obj(walls["front_wall"], (0.70, 0.72, 0.60))
    ds.obj(walls["left_wall"], (0.55, 0.65, 0.70))
    ds.obj(walls["right_wall"], (0.75, 0.60, 0.55))
    ds.obj(box_mesh("cabinet", (0.02, 0.0, 0.9), (0.62, 1.0, 1.9)), (0.60, 0.45, 0.30))
    ds.obj(torus_mesh("torus", (3.4, 0.15, 1.7), 0.42, 0.15), ds.texture("torus_checker.png", checker_picture()))
    ds.sphere("sphere", (1.6, 0.5, 2.6), 0.5, ds.texture("sphere_stripes.png", sphere_stripes_picture()))
    lx, lz, h = 1.4, 3.2, 0.25
    area = Mesh("area_light")
    ly = Y - 0.02
    q = [(lx + h, ly, lz - h), (lx + h, ly, lz + h), (lx - h, ly, lz + h), (lx - h, ly, lz - h)]
    assert cross(sub(q[1], q[0]), sub(q[2], q[0]))[1] < 0
    area.add_face(q)
    ds.obj(area, (0.0, 0.0, 0.0), emitter=(25.0, 24.0, 20.0))
    ds.emitters = [
        '    <emitter type="point" id="point_light">',
        '        <point name="position" value="2.6, 2.3, 1.6"/>',
        '        <rgb name="intensity" value="9, 8.5, 7.5"/>',
        '    </emitter>',
        '    <emitter type="spot" id="spot_light">',
        '        <transform name="to_world"><lookat origin="4.6, 2.6, 0.4" target="3.4, 0.15, 1.7" up="0, 1, 0"/></transform>',
        '        <rgb name="intensity" value="30, 26, 20"/>',
        '        <float name="cutoff_angle" value="25"/>',
        '        <float name="beam_width" value="18"/>',
        '    </emitter>']
    Yu = (0, 1, 0)
    c = (2.5, 0.6, 2.0)
    ds.sensors = [
        ("view_corner_fl", (0.3, 1.7, 0.3), c, Yu, 75),
        ("view_corner_fr", (4.7, 1.7, 0.3), c, Yu, 75),
        ("view_corner_bl", (0.3, 1.7, 3.7), c, Yu, 75),
        ("view_corner_br", (4.7, 1.7, 3.7), c, Yu, 75),
        ("view_high_fl", (0.3, 2.6, 0.3), (2.6, 0.3, 2.3), Yu, 80),
        ("view_high_br", (4.7, 2.6, 3.7), (2.3, 0.3, 1.6), Yu, 80),
        ("view_low_front", (2.5, 0.3, 0.15), (2.5, 0.6, 4.0), Yu, 85),
        ("view_low_right", (4.85, 0.35, 2.0), (1.6, 0.5, 2.6), Yu, 75),
        ("view_sphere", (2.8, 1.2, 1.6), (1.6, 0.5, 2.6), Yu, 60),
        ("view_torus", (3.3, 1.3, 0.6), (3.4, 0.15, 1.7), Yu, 60),
        ("view_ceiling", (2.5, 0.9, 2.0), (2.5, 2.8, 2.3), Yu, 95),
        ("view_top", (2.5, 2.7, 2.0), (2.5, 0.0, 2.01), (0, 0, 1), 100),
        ("view_cabinet_back", (1.1, 1.3, 3.4), (0.3, 0.5, 1.9), Yu, 70),
        ("view_cabinet_front", (0.9, 0.8, 0.1), (0.25, 0.45, 0.9), Yu, 75),
        ("view_cabinet_side", (1.9, 0.7, 0.35), (0.3, 0.5, 0.95), Yu, 60),
    ]
    ds.unseen_faces = {"cabinet/2"}   # its -x side, 2 cm from the left wall
    ds.unseen_expected = ("the back of the cabinet and the strip of left wall behind it, the floor "
                          "under the cabinet, the torus and the sphere, the underside of the torus "
                          "and of the sphere near their contact with the floor")
    return ds


MAKERS = {"cbox": make_cbox, "cbox-blue-ceiling": make_blue_ceiling, "cbox-picture": make_picture,
          "cbox-colour-light": make_colour_light, "room-lights": make_room}


def write_dataset(ds: Dataset):
    d = DATASETS / ds.name
    (d / "meshes").mkdir(parents=True, exist_ok=True)
    for name, m in ds.meshes.items():
        m.write(d / "meshes" / f"{name}.obj", ds.title)
    if ds.textures:
        (d / "textures").mkdir(exist_ok=True)
        for fname, img in ds.textures.items():
            write_png(d / "textures" / fname, img)
    (d / "truth.xml").write_text(scene_xml(ds, truth=True))
    (d / "scene.xml").write_text(scene_xml(ds, truth=False))
    write_readme(ds)


# --------------------------------------------------------------------------------------------
# rendering and noise
# --------------------------------------------------------------------------------------------


def mitsuba(threads):
    import drjit as dr
    import mitsuba as mi
    mi.set_variant("scalar_rgb")
    if threads:
        dr.set_thread_count(threads)
    return mi


def render_scene(mi, scene_path: Path, out: Path, spp, defines, noise_views, log_name, sampler="multijitter"):
    """Renders every sensor with seed 0 to out/<id>.exr (half RGB); the first `noise_views` again
    with seed 1 to measure the noise. Returns the render record."""
    out.mkdir(parents=True, exist_ok=True)
    scene = mi.load_file(str(scene_path), **defines)
    sensors = scene.sensors()
    names = [MR.sensor_name(s, i) for i, s in enumerate(sensors)]
    rec = {"spp": spp, "res": RES, "seconds": {}, "cpu_seconds": {}, "noise": {}, "variant": mi.variant(),
           "mitsuba": mi.__version__, "sampler": sampler,
           "defines": defines}
    for old in out.glob("*.exr"):
        if old.stem not in names:
            old.unlink()
    for i, name in enumerate(names):
        t, c = time.time(), time.process_time()
        img = np.array(mi.render(scene, sensor=i, spp=spp, seed=0))
        rec["seconds"][name] = round(time.time() - t, 2)
        rec["cpu_seconds"][name] = round(time.process_time() - c, 2)
        mi.Bitmap(img.astype(np.float16)).write(str(out / f"{name}.exr"))
        print(f"{log_name}: {name} {spp} spp {rec['seconds'][name]:.1f} s", flush=True)
        if i < noise_views:
            img2 = np.array(mi.render(scene, sensor=i, spp=spp, seed=1))
            rec["noise"][name] = noise_of(img, img2)
            print(f"{log_name}: {name} noise {rec['noise'][name]}", flush=True)
    rec["total_seconds"] = round(sum(rec["seconds"].values()), 1)
    rec["total_cpu_seconds"] = round(sum(rec["cpu_seconds"].values()), 1)
    if rec["noise"]:
        rec["noise_mean"] = {k: round(float(np.mean([v[k] for v in rec["noise"].values()])), 5)
                             for k in next(iter(rec["noise"].values()))}
    return rec


def noise_of(a, b):
    """a, b: renders of one view with two seeds. rel_std: std(a - b)/sqrt(2) over the whole image
    divided by the image's mean (luminance); rel_median: median over pixels of
    |a - b|/sqrt(2)/((a + b)/2) (luminance, pixels brighter than 1 % of the mean; the median of
    |N(0, s)| is 0.674 s, so it is divided by 0.674 to read as a std)."""
    w = np.array([0.2126, 0.7152, 0.0722])
    ya, yb = a[..., :3].astype(np.float64) @ w, b[..., :3].astype(np.float64) @ w
    mean = 0.5 * (ya + yb)
    diff = (ya - yb) / math.sqrt(2)
    m = mean > 0.01 * mean.mean()
    return {"rel_std": round(float(diff.std() / mean.mean()), 5),
            "rel_median": round(float(np.median(np.abs(diff[m]) / mean[m]) / 0.6745), 5)}


# --------------------------------------------------------------------------------------------
# coverage: sample points on every shape, count the sensors that see each point
# --------------------------------------------------------------------------------------------

MAX_ANGLE = 80.0


def sample_shape(ds, s, rng, density):
    """Points, normals and face index (-1 for spheres) on a shape, about `density` per unit area
    (at least 200 per face)."""
    if s["kind"] == "sphere":
        c, r = np.array(s["centre"]), s["radius"]
        n = max(2000, int(4 * math.pi * r * r * density))
        v = rng.normal(size=(n, 3))
        v /= np.linalg.norm(v, axis=1, keepdims=True)
        return c + r * v, v, np.full(n, -1)
    tris, fid = ds.meshes[s["id"]].triangles()
    e1, e2 = tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
    cr = np.cross(e1, e2)
    area = 0.5 * np.linalg.norm(cr, axis=1)
    nrm = cr / np.linalg.norm(cr, axis=1, keepdims=True)
    nfaces = fid.max() + 1
    face_area = np.bincount(fid, weights=area, minlength=nfaces)
    pts, nors, fids = [], [], []
    if nfaces > 12:      # a tessellated mesh: one budget for the whole shape
        total = max(3000, int(area.sum() * density))
        k = rng.choice(len(tris), size=total, p=area / area.sum())
    else:
        k = np.concatenate([rng.choice(np.where(fid == f)[0], size=max(200, int(face_area[f] * density)),
                                       p=area[fid == f] / face_area[f]) for f in range(nfaces)])
    u, v = rng.random(len(k)), rng.random(len(k))
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    p = tris[k, 0] + u[:, None] * e1[k] + v[:, None] * e2[k]
    return p, nrm[k], fid[k] if nfaces <= 12 else np.full(len(k), -1)


def coverage(ds: Dataset, mi, min_views=3):
    scene = mi.load_file(str(DATASETS / ds.name / "truth.xml"), spp=1)
    rng = np.random.default_rng(1)
    extent = 559.2 if ds.name.startswith("cbox") else max(ROOM)
    density = 6000.0 / (extent * extent)        # points per unit area: ~6000 on a wall
    eps = 1e-4 * extent
    result = {"max_angle_deg": MAX_ANGLE, "min_views": min_views, "shapes": {}}
    for s in ds.shapes:
        p, n, fid = sample_shape(ds, s, rng, density)
        nviews = np.zeros(len(p), dtype=int)
        seen_by = []
        for sid, origin, target, up, fov in ds.sensors:
            o = np.array(origin, dtype=np.float64)
            d = np.array(norm(sub(target, origin)))
            l_ = np.array(norm(cross(up, tuple(d))))
            u_ = np.cross(d, l_)
            rel = p - o
            z = rel @ d
            t = math.tan(math.radians(fov) / 2)
            with np.errstate(divide="ignore", invalid="ignore"):
                inside = (z > 1e-6) & (np.abs(rel @ l_) < t * z) & (np.abs(rel @ u_) < t * z)
            dist = np.linalg.norm(rel, axis=1)
            cosang = -(rel * n).sum(1) / np.maximum(dist, 1e-12)
            cand = np.where(inside & (cosang > math.cos(math.radians(MAX_ANGLE))))[0]
            seen = np.zeros(len(p), dtype=bool)
            for i in cand:
                dirn = rel[i] / dist[i]
                ray = mi.Ray3f(mi.Point3f(*o), mi.Vector3f(*dirn))
                ray.maxt = float(dist[i] - eps)
                seen[i] = not bool(scene.ray_test(ray))
            nviews += seen
            seen_by.append((sid, seen))
        faces = {}
        for f in sorted(set(fid.tolist())):
            m = fid == f
            share = {sid: float(seen[m].mean()) for sid, seen in seen_by}
            faces["all" if f < 0 else str(f)] = {
                "seen_1": round(float((nviews[m] >= 1).mean()), 3),
                f"seen_{min_views}": round(float((nviews[m] >= min_views).mean()), 3),
                "views_10pct": sum(v >= 0.10 for v in share.values()),
                "share_per_view": {k: round(v, 3) for k, v in share.items() if v > 0}}
        result["shapes"][s["id"]] = {"emitter": bool(s["emitter"]), "faces": faces}
    # verdict, for every face of every non-emitter: at least min_views sensors see 10 % of it or
    # more each (the example's check_coverage.py asks 200 px in 3 views), and half of it is seen
    bad = []
    for sid, r in result["shapes"].items():
        if r["emitter"]:
            continue
        for f, c in r["faces"].items():
            if f"{sid}/{f}" in ds.unseen_faces:
                continue
            if c["seen_1"] < 0.5 or c["views_10pct"] < min_views:
                bad.append(f"{sid}/{f}")
    result["insufficient"] = bad
    result["unseen_by_design"] = sorted(ds.unseen_faces)
    result["ok"] = not bad
    return result


def print_coverage(name, cov):
    k = f"seen_{cov['min_views']}"
    print(f"{name}: coverage (face: share of area seen by >= 1 / >= {cov['min_views']} sensors / "
          f"sensors seeing >= 10 %; angle < "
          f"{cov['max_angle_deg']:g} deg)")
    for sid, r in cov["shapes"].items():
        cells = "  ".join(f"{f}:{c['seen_1']:.2f}/{c[k]:.2f}/{c['views_10pct']}v" for f, c in r["faces"].items())
        print(f"  {sid:14s}{' (emitter)' if r['emitter'] else '':10s} {cells}")
    print(f"{name}: coverage {'ok' if cov['ok'] else 'INSUFFICIENT: ' + ', '.join(cov['insufficient'])}")


# --------------------------------------------------------------------------------------------
# README
# --------------------------------------------------------------------------------------------


def write_readme(ds: Dataset):
    d = DATASETS / ds.name
    rec = json.loads((d / "render.json").read_text()) if (d / "render.json").exists() else None
    cov = json.loads((d / "coverage.json").read_text()) if (d / "coverage.json").exists() else None
    ids = ", ".join(f"`{s['id']}`" for s in ds.shapes)
    lines = [f"# {ds.name}: {ds.title}", "", ds.about, "",
             "- `truth.xml`: the scene with the true reflectances/textures; the views are rendered from it.",
             "- `scene.xml`: the same scene for `delight recover` (identical geometry, emitters, sensors "
             "and shape ids; every non-emitting reflectance is a placeholder rgb 0.5).",
             f"- shapes (ids): {ids}. OBJ meshes in `meshes/` (face normals; walls carry planar uvs "
             "so that pictures appear upright seen from inside).",
             ]
    if ds.textures:
        lines.append("- `textures/`: " + ", ".join(f"`{t}`" for t in ds.textures)
                     + " — 8-bit sRGB PNG drawn by the script (Mitsuba decodes them to linear: the true "
                     "albedo is the sRGB-decoded value), bitmap filter bilinear, wrap clamp.")
    lines.append(f"- sensors: {len(ds.sensors)} ({', '.join(s[0] for s in ds.sensors)}), {RES}², "
                 "box filter, multijitter sampler, integrator `path` with `max_depth` -1 "
                 "(unlimited, Russian roulette from depth 5).")
    lines.append(f"- parts no sensor sees: {ds.unseen_expected}.")
    lines += ["", "## Views", ""]
    if rec:
        lines += [f"`views/<sensor id>.exr`: half-float RGB EXR, rendered by Mitsuba {rec['mitsuba']} "
                  f"({rec['variant']}, sampler {rec['sampler']}) from `truth.xml` at {rec['spp']} spp, "
                  f"seed 0; {rec['total_cpu_seconds']:.0f} CPU seconds in all ({rec['total_seconds']:.0f} s wall on a "
                  f"shared 2-core machine; {min(rec['cpu_seconds'].values()):.0f}–"
                  f"{max(rec['cpu_seconds'].values()):.0f} CPU s a view), not counting the noise renders.", ""]
        if rec.get("noise"):
            lines += ["Noise (views rendered again with seed 1; `rel_std` = std(a − b)/√2 over the image "
                      "divided by the mean, luminance; `rel_median` = median per-pixel |a − b|/√2 / mean, "
                      "as a std):", "", "| view | rel_std | rel_median |", "|---|---|---|"]
            for v, n in rec["noise"].items():
                lines.append(f"| {v} | {100 * n['rel_std']:.2f} % | {100 * n['rel_median']:.2f} % |")
            lines.append("")
    else:
        lines += ["Not rendered yet: run the command below with `--render`.", ""]
    lines += ["## Coverage", ""]
    if cov:
        k = f"seen_{cov['min_views']}"
        lines += [f"Share of each face's area seen by ≥ 1 / ≥ {cov['min_views']} sensors (unoccluded, "
                  f"inside the frustum, at < {cov['max_angle_deg']:g}° from the normal; random points on "
                  "the surface). Faces are numbered as in the OBJ.", "",
                  "| shape | faces (face: share seen by ≥1 / ≥3 sensors / number of sensors that see ≥ 10 % of it) |", "|---|---|"]
        for sid, r in cov["shapes"].items():
            cells = ", ".join(f"{f}: {c['seen_1']:.2f} / {c[k]:.2f} / {c['views_10pct']}" for f, c in r["faces"].items())
            lines.append(f"| {sid}{' (emitter)' if r['emitter'] else ''} | {cells} |")
        lines += ["", "Verdict: " + ("ok — every face of every non-emitting shape is seen by ≥ 3 sensors "
                                     "that each see ≥ 10 % of it, and ≥ 50 % of it is seen at all"
                                     if cov["ok"] else "INSUFFICIENT: " + ", ".join(cov["insufficient"])), ""]
    else:
        lines += ["Run the command below with `--coverage`.", ""]
    lines += ["## Regenerate", "",
              f"    .venv/bin/python tools/datasets/make_datasets.py --only {ds.name} --coverage --render"
              f" --spp {rec['spp'] if rec else ds.spp}", "",
              "(writes every file of this folder; one Mitsuba render process, two threads by default).", ""]
    (d / "README.md").write_text("\n".join(lines))


# --------------------------------------------------------------------------------------------


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", action="append", choices=sorted(MAKERS), help="only these datasets")
    ap.add_argument("--render", action="store_true", help="render the views with Mitsuba 3")
    ap.add_argument("--spp", type=int, default=DEFAULT_SPP)
    ap.add_argument("--coverage", action="store_true", help="check which surfaces the sensors see")
    ap.add_argument("--noise-views", type=int, default=NOISE_VIEWS,
                    help="views rendered with a second seed for the noise estimate")
    ap.add_argument("--threads", type=int, default=2,
                    help="Mitsuba threads (0: Mitsuba's default; 1 deadlocks Mitsuba 3.9's EXR writer)")
    ap.add_argument("--example", action="store_true",
                    help="render examples/cornell-box/views instead of the datasets")
    args = ap.parse_args(argv)

    if args.example:
        mi = mitsuba(args.threads)
        rec = render_scene(mi, EXAMPLE / "scene.xml", EXAMPLE / "views", args.spp,
                           {"max_depth": "-1"}, args.noise_views, "cornell-box", sampler="independent")
        (EXAMPLE / "views" / "render.json").write_text(json.dumps(rec, indent=1) + "\n")
        return 0

    ok = True
    for name in args.only or list(MAKERS):
        ds = MAKERS[name]()
        ds.spp = args.spp
        write_dataset(ds)
        print(f"{name}: wrote {DATASETS / name}", flush=True)
        if args.coverage:
            mi = mitsuba(args.threads)
            cov = coverage(ds, mi)
            (DATASETS / name / "coverage.json").write_text(json.dumps(cov, indent=1) + "\n")
            print_coverage(name, cov)
            ok &= cov["ok"]
        if args.render:
            mi = mitsuba(args.threads)
            rec = render_scene(mi, DATASETS / name / "truth.xml", DATASETS / name / "views", args.spp,
                               {}, args.noise_views, name)
            (DATASETS / name / "render.json").write_text(json.dumps(rec, indent=1) + "\n")
        write_readme(ds)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
