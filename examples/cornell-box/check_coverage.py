#!/usr/bin/env python3
"""Counts, with Mitsuba 3's `aov` integrator (shape_index, prim_index), how many pixels of each
sensor see each face of each shape, and checks that every face is seen by at least MIN_VIEWS
sensors with at least MIN_PIXELS pixels each, at a view angle under MAX_ANGLE degrees.

    .venv/bin/python examples/cornell-box/check_coverage.py [--res 256]
Exit 0 when the views cover every face; prints the table either way.
"""
import argparse
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
MIN_VIEWS = 3
MIN_PIXELS = 200      # at 256 x 256
MAX_ANGLE = 80.0      # between the view ray and the face normal
FACE_NAMES = {"short_box": ["top", "+x side", "front (-z)", "-x side", "back (+z)"],
              "tall_box": ["top", "+x side", "back (+z)", "-x side", "front (-z)"]}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--res", type=int, default=256)
    args = ap.parse_args()
    import mitsuba as mi
    mi.set_variant("scalar_rgb")
    # optimize=False: Mitsuba would otherwise merge the meshes that share a BSDF into one shape
    scene = mi.load_file(str(HERE / "scene.xml"), optimize=False, res=args.res, spp=4)
    integ = mi.load_dict({"type": "aov", "aovs": "si:shape_index,pi:prim_index,n:geo_normal,p:position"})
    shapes = [s.id() for s in scene.shapes()]
    faces = [(s, f) for s in shapes for f in range(len(FACE_NAMES.get(s, ["all"])))]
    scale = (args.res / 256.0) ** 2
    counts = {}
    views = [s.id() for s in scene.sensors()]
    for vi, sensor in enumerate(scene.sensors()):
        a = np.array(mi.render(scene, sensor=vi, integrator=integ, spp=4, seed=0))
        # channels of the returned tensor: si, pi, n.xyz, p.xyz (the film's RGB is not included)
        si = np.rint(a[..., 0]).astype(int) - 1  # 1-based; 0 (now -1): no hit
        pi = np.rint(a[..., 1]).astype(int)
        n = a[..., 2:5]
        p = a[..., 5:8].astype(np.float64)
        hit = np.abs(n).sum(-1) > 0.5
        cam = np.array(sensor.world_transform().translation(), dtype=np.float64).ravel()
        d = p - cam
        d /= np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-9)
        cosang = -(d * n).sum(-1)
        good = hit & (cosang > np.cos(np.radians(MAX_ANGLE)))
        for s_idx, sname in enumerate(shapes):
            nf = len(FACE_NAMES.get(sname, ["all"]))
            for f in range(nf):
                m = good & (si == s_idx) & ((pi // 2 == f) if nf > 1 else True)
                counts[(sname, f, views[vi])] = int(m.sum())
    ok = True
    print(f"{'shape / face':28s} " + " ".join(f"{v[5:][:10]:>10s}" for v in views) + "  views")
    for sname, f in faces:
        label = sname + ("" if sname not in FACE_NAMES else " " + FACE_NAMES[sname][f])
        row = [counts[(sname, f, v)] for v in views]
        nviews = sum(c >= MIN_PIXELS * scale for c in row)
        need = 1 if sname == "light" else MIN_VIEWS
        ok &= nviews >= need
        print(f"{label:28s} " + " ".join(f"{c:10d}" for c in row) + f"  {nviews:5d}"
              + ("" if nviews >= need else "  <-- too few"))
    print("coverage ok" if ok else "coverage INSUFFICIENT")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
