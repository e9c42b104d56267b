#!/usr/bin/env python3
"""Randomised differential testing of delight's scene interpretation against Mitsuba 3.

Run by hand (not part of ctest):

    .venv/bin/python tests/conformance/random_scenes.py geometry --n 200 [--seed S]
    .venv/bin/python tests/conformance/random_scenes.py images --n 20 [--spp 512] [--depth 2]
    .venv/bin/python tests/conformance/random_scenes.py one-image SCENE.xml   # re-check one scene

geometry: scenes of random shapes (rectangle, cube, disk, sphere, cylinder, obj, ply) under random
  transforms (translate, uniform / non-uniform / negative scale, rotate about unit and non-unit
  axes given as value= or x/y/z, matrix, lookat), flip_normals; per shape, the surface area from
  `delight info` against Mitsuba's shape.surface_area(). Tolerance: 2e-5 relative for exact
  shapes (info prints 6 significant digits), 1e-3 for the tessellated sphere/disk/cylinder.
  Expected differences: a disk or cylinder under a rotate about a non-unit axis (Mitsuba's
  surface_area() uses to_world's matrix, its intersection the stored inverse, which delight
  follows: the `images` mode agrees there), and a cylinder under non-uniform scale (Mitsuba's
  area formula 2π·|M·x|·|M·z| is not the drawn shape's).
images: 2-4 shapes with diffuse / twosided BSDFs, area / point / spot / constant emitters, a
  perspective sensor with random fov / fov_axis / focal_length, lookat or matrix to_world,
  non-square film, crop, principal point offsets, near_clip and a box filter. Mitsuba (path,
  max_depth D) and delight render the same scene; whole-image channel means and 8x8 tile means
  are compared in units of the Monte-Carlo noise, estimated from two Mitsuba renders with
  different seeds. Failing scenes are kept under the work folder with both images.

Environment: DELIGHT_BIN (default: build/delight of this checkout), DELIGHT_WORK (default
/tmp/delight-random). Only the standard library, numpy and mitsuba are used.
"""
import argparse
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
DELIGHT = Path(os.environ.get("DELIGHT_BIN", ROOT / "build" / "delight"))
WORK = Path(os.environ.get("DELIGHT_WORK", "/tmp/delight-random"))

_mi = None


def mitsuba():
    global _mi
    if _mi is None:
        import mitsuba as mi
        mi.set_variant("scalar_rgb")
        mi.set_log_level(mi.LogLevel.Error)
        _mi = mi
    return _mi


def f(x):
    return f"{x:.9g}"


def vec(v):
    return ", ".join(f(x) for x in v)


# --- random transforms ------------------------------------------------------------------------

def rand_axis(rng, unit):
    a = rng.normal(size=3)
    if rng.random() < 0.3:  # a coordinate axis
        a = np.zeros(3)
        a[rng.integers(3)] = 1.0
    a /= np.linalg.norm(a)
    if not unit:
        a *= rng.uniform(0.5, 2.0)
    return a


def rand_op(rng, allow_scale=True, allow_nonuniform=True, kinds=None):
    kinds = kinds or ["translate", "scale", "rotate", "matrix", "lookat"]
    if not allow_scale:
        kinds = [k for k in kinds if k not in ("scale", "matrix")]
    k = kinds[rng.integers(len(kinds))]
    if k == "translate":
        t = rng.uniform(-2, 2, 3)
        if rng.random() < 0.5:
            return f'<translate value="{vec(t)}"/>'
        comps = [c for c in "xyz" if rng.random() < 0.7] or ["x"]
        return "<translate " + " ".join(f'{c}="{f(t["xyz".index(c)])}"' for c in comps) + "/>"
    if k == "scale":
        r = rng.random()
        if r < 0.3 or not allow_nonuniform:
            s = rng.uniform(0.3, 2.5) * (-1 if rng.random() < 0.25 else 1)
            return f'<scale value="{f(s)}"/>'
        s = rng.uniform(0.3, 2.5, 3) * np.where(rng.random(3) < 0.2, -1, 1)
        if r < 0.6:
            return f'<scale value="{vec(s)}"/>'
        comps = [c for c in "xyz" if rng.random() < 0.6] or ["z"]
        return "<scale " + " ".join(f'{c}="{f(s["xyz".index(c)])}"' for c in comps) + "/>"
    if k == "rotate":
        unit = rng.random() < 0.6 or not allow_nonuniform
        a = rand_axis(rng, unit)
        ang = rng.uniform(-180, 180)
        if rng.random() < 0.5:
            return f'<rotate value="{vec(a)}" angle="{f(ang)}"/>'
        comps = [c for c in "xyz" if abs(a["xyz".index(c)]) > 0] or ["z"]
        return "<rotate " + " ".join(f'{c}="{f(a["xyz".index(c)])}"' for c in comps) + f' angle="{f(ang)}"/>'
    if k == "matrix":
        while True:
            m = np.eye(4)
            m[:3, :3] = rng.uniform(-1.5, 1.5, (3, 3)) if allow_nonuniform else np.eye(3) * rng.uniform(0.5, 2)
            m[:3, 3] = rng.uniform(-2, 2, 3)
            if abs(np.linalg.det(m[:3, :3])) > 0.2:
                break
        if rng.random() < 0.3:
            return f'<matrix value="{" ".join(f(x) for x in m[:3, :3].ravel())}"/>'
        return f'<matrix value="{" ".join(f(x) for x in m.ravel())}"/>'
    # lookat
    o = rng.uniform(-2, 2, 3)
    t = o + rng.normal(size=3)
    up = rng.normal(size=3)
    if rng.random() < 0.2:
        return f'<lookat origin="{vec(o)}" target="{vec(t)}"/>'
    return f'<lookat origin="{vec(o)}" target="{vec(t)}" up="{vec(up)}"/>'


def rand_transform(rng, name="to_world", nops=None, **kw):
    n = rng.integers(0, 4) if nops is None else nops
    if n == 0:
        return ""
    return f'<transform name="{name}">' + "".join(rand_op(rng, **kw) for _ in range(n)) + "</transform>"


# --- random shapes ----------------------------------------------------------------------------

def write_mesh_files(folder: Path, rng, idx):
    """A small random mesh (a bumpy grid with a quad or two) as OBJ and PLY."""
    nx, ny = rng.integers(2, 4), rng.integers(2, 4)
    pts = []
    for j in range(ny + 1):
        for i in range(nx + 1):
            pts.append((2 * i / nx - 1, 2 * j / ny - 1, rng.uniform(-0.3, 0.3)))
    quads = []
    for j in range(ny):
        for i in range(nx):
            a = j * (nx + 1) + i
            quads.append((a, a + 1, a + nx + 2, a + nx + 1))
    obj = folder / f"mesh{idx}.obj"
    with open(obj, "w") as fo:
        for p in pts:
            fo.write("v %s\n" % " ".join(f(x) for x in p))
        for q in quads:
            if rng.random() < 0.5:
                fo.write("f %d %d %d %d\n" % tuple(v + 1 for v in q))
            else:
                fo.write("f %d %d %d\nf %d %d %d\n" % (q[0] + 1, q[1] + 1, q[2] + 1, q[0] + 1, q[2] + 1, q[3] + 1))
    ply = folder / f"mesh{idx}.ply"
    tris = [t for q in quads for t in ((q[0], q[1], q[2]), (q[0], q[2], q[3]))]
    with open(ply, "w") as fp:
        fp.write("ply\nformat ascii 1.0\nelement vertex %d\nproperty float x\nproperty float y\nproperty float z\n"
                 "element face %d\nproperty list uchar int vertex_indices\nend_header\n" % (len(pts), len(tris)))
        for p in pts:
            fp.write(" ".join(f(x) for x in p) + "\n")
        for t in tris:
            fp.write("3 %d %d %d\n" % t)
    return obj.name, ply.name


def rand_shape(rng, folder, idx, types=None, inner="", transform_kw=None):
    types = types or ["rectangle", "cube", "disk", "sphere", "cylinder", "obj", "ply"]
    t = types[rng.integers(len(types))]
    props = ""
    if t == "sphere":
        if rng.random() < 0.6:
            props += f'<point name="center" value="{vec(rng.uniform(-1, 1, 3))}"/>'
        if rng.random() < 0.6:
            props += f'<float name="radius" value="{f(rng.uniform(0.2, 1.5))}"/>'
    elif t == "cylinder":
        if rng.random() < 0.7:
            p0 = rng.uniform(-1, 1, 3)
            p1 = p0 + rng.normal(size=3)
            props += f'<point name="p0" value="{vec(p0)}"/><point name="p1" value="{vec(p1)}"/>'
        if rng.random() < 0.6:
            props += f'<float name="radius" value="{f(rng.uniform(0.2, 1.0))}"/>'
    elif t in ("obj", "ply"):
        o, p = write_mesh_files(folder, rng, idx)
        props += f'<string name="filename" value="{o if t == "obj" else p}"/>'
    if rng.random() < 0.3:
        props += '<boolean name="flip_normals" value="true"/>'
    props += rand_transform(rng, **(transform_kw or {}))
    return t, f'<shape type="{t}" id="s{idx}">{props}{inner}</shape>'


# --- delight ----------------------------------------------------------------------------------

def delight_info(scene: Path):
    r = subprocess.run([str(DELIGHT), "info", str(scene), "--threads", "1"], capture_output=True, text=True)
    if r.returncode != 0:
        return None, r.stderr.strip()
    areas = {}
    for line in r.stdout.splitlines():
        m = re.match(r"\s+(\S+)\s+(\S+)\s+(\d+) triangles\s+area (\S+)", line)
        if m:
            areas[m.group(1)] = float(m.group(4))
    return areas, r.stderr.strip()


def run_geometry(args):
    mi = mitsuba()
    rng = np.random.default_rng(args.seed)
    folder = WORK / "geometry"
    folder.mkdir(parents=True, exist_ok=True)
    fails = 0
    worst = {}
    for it in range(args.n):
        shapes = [rand_shape(rng, folder, i) for i in range(3)]
        xml = '<scene version="3.0.0">' + "".join(s for _, s in shapes) + "</scene>"
        path = folder / f"g{it}.xml"
        path.write_text(xml)
        try:
            scene = mi.load_file(str(path))
            ref = {s.id(): s.surface_area() for s in scene.shapes()}
            ref_err = None
        except Exception as e:  # noqa: BLE001
            ref, ref_err = None, str(e).splitlines()[0]
        ours, err = delight_info(path)
        if ref is None or ours is None:
            if (ref is None) != (ours is None):
                fails += 1
                print(f"[{path.name}] load differs: mitsuba {'error: ' + ref_err if ref is None else 'ok'}; "
                      f"delight {'error: ' + err if ours is None else 'ok'}")
            continue
        for (t, sxml) in shapes:
            sid = re.search(r'id="(s\d+)"', sxml).group(1)
            a, b = ours.get(sid), float(ref[sid])
            rel = abs(a - b) / max(abs(b), 1e-12)
            tol = 1e-3 if t in ("sphere", "disk", "cylinder") else 2e-5
            worst[t] = max(worst.get(t, 0.0), rel)
            if rel > tol:
                fails += 1
                print(f"[{path.name}] {sid} {t}: delight area {a:.6g}, mitsuba {b:.6g} (rel {rel:.2e})\n    {sxml}")
    print("worst relative area difference per type:", {k: f"{v:.1e}" for k, v in sorted(worst.items())})
    print(f"{fails} failures in {args.n} scenes")
    return 1 if fails else 0


# --- images -----------------------------------------------------------------------------------

def rand_color(rng, lo=0.2, hi=0.9):
    return vec(rng.uniform(lo, hi, 3))


def rand_bsdf(rng):
    d = f'<bsdf type="diffuse"><rgb name="reflectance" value="{rand_color(rng)}"/></bsdf>'
    if rng.random() < 0.4:
        return f'<bsdf type="twosided">{d}</bsdf>'
    return d if rng.random() < 0.9 else ""


def look_matrix(o, t, up):
    d = t - o
    d /= np.linalg.norm(d)
    left = np.cross(up, d)
    left /= np.linalg.norm(left)
    u = np.cross(d, left)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = left, u, d, o
    return m


def rand_sensor(rng, spp, features):
    w, h = (64, 48) if rng.random() < 0.6 else (48, 64)
    props = ""
    if "fov" in features and rng.random() < 0.8:
        axis = ["x", "y", "diagonal", "smaller", "larger"][rng.integers(5)]
        props += f'<float name="fov" value="{f(rng.uniform(25, 75))}"/><string name="fov_axis" value="{axis}"/>'
    elif "fov" in features:
        props += f'<string name="focal_length" value="{f(rng.uniform(18, 50))}mm"/>'
    else:
        props += '<float name="fov" value="45"/>'
    o = rng.normal(size=3)
    o = o / np.linalg.norm(o) * rng.uniform(4, 6)
    t = rng.uniform(-0.3, 0.3, 3)
    up = rng.normal(size=3)
    if "camera_matrix" in features and rng.random() < 0.4:
        m = look_matrix(o, t, up)
        props += f'<transform name="to_world"><matrix value="{" ".join(f(x) for x in m.ravel())}"/></transform>'
    else:
        props += f'<transform name="to_world"><lookat origin="{vec(o)}" target="{vec(t)}" up="{vec(up)}"/></transform>'
    if "ppo" in features and rng.random() < 0.5:
        props += f'<float name="principal_point_offset_x" value="{f(rng.uniform(-0.15, 0.15))}"/>'
        props += f'<float name="principal_point_offset_y" value="{f(rng.uniform(-0.15, 0.15))}"/>'
    if "near_clip" in features and rng.random() < 0.3:
        props += f'<float name="near_clip" value="{f(rng.uniform(3, 5))}"/>'
    film = f'<integer name="width" value="{w}"/><integer name="height" value="{h}"/>'
    if "crop" in features and rng.random() < 0.4:
        cw, ch = int(rng.integers(16, w)), int(rng.integers(16, h))
        cx, cy = int(rng.integers(0, w - cw + 1)), int(rng.integers(0, h - ch + 1))
        film += (f'<integer name="crop_offset_x" value="{cx}"/><integer name="crop_offset_y" value="{cy}"/>'
                 f'<integer name="crop_width" value="{cw}"/><integer name="crop_height" value="{ch}"/>')
    film += '<rfilter type="box"/>'
    return (f'<sensor type="perspective">{props}<film type="hdrfilm">{film}</film>'
            f'<sampler type="independent"><integer name="sample_count" value="{spp}"/></sampler></sensor>')


def rand_emitters(rng, features):
    out = []
    kinds = [k for k in ("point", "spot", "constant") if k in features]
    for _ in range(rng.integers(1, 3)):
        if not kinds:
            break
        k = kinds[rng.integers(len(kinds))]
        p = rng.normal(size=3)
        p = p / np.linalg.norm(p) * rng.uniform(2.5, 4)
        if k == "point":
            if rng.random() < 0.5:
                out.append(f'<emitter type="point"><point name="position" value="{vec(p)}"/>'
                           f'<rgb name="intensity" value="{rand_color(rng, 5, 20)}"/></emitter>')
            else:
                out.append(f'<emitter type="point"><transform name="to_world"><translate value="{vec(p)}"/></transform>'
                           f'<rgb name="intensity" value="{rand_color(rng, 5, 20)}"/></emitter>')
        elif k == "spot":
            cut = rng.uniform(10, 60)
            props = f'<float name="cutoff_angle" value="{f(cut)}"/>'
            if rng.random() < 0.6:
                props += f'<float name="beam_width" value="{f(rng.uniform(0, cut))}"/>'
            t = rng.uniform(-0.5, 0.5, 3)
            out.append(f'<emitter type="spot"><transform name="to_world"><lookat origin="{vec(p)}" target="{vec(t)}"/>'
                       f'</transform><rgb name="intensity" value="{rand_color(rng, 10, 40)}"/>{props}</emitter>')
        else:
            kinds.remove("constant")  # Mitsuba takes one environment emitter per scene
            out.append(f'<emitter type="constant"><rgb name="radiance" value="{rand_color(rng, 0.2, 0.6)}"/></emitter>')
    return out


ALL_FEATURES = {"fov", "camera_matrix", "ppo", "near_clip", "crop", "point", "spot", "constant", "area",
                "shape_transform"}


def rand_image_scene(rng, folder, spp, features, shape_types=None):
    parts = []
    n = int(rng.integers(2, 5))
    have_light = False
    for i in range(n):
        inner = rand_bsdf(rng)
        if "area" in features and rng.random() < 0.3:
            inner += f'<emitter type="area"><rgb name="radiance" value="{rand_color(rng, 1, 4)}"/></emitter>'
            have_light = True
        tkw = {} if "shape_transform" in features else {"nops": 0}
        t, sx = rand_shape(rng, folder, i, types=shape_types, inner=inner, transform_kw=tkw)
        # place it: shrink and move about the origin, after the shape's own transform
        c = rng.uniform(-1.2, 1.2, 3)
        place = f'<scale value="{f(rng.uniform(0.4, 0.8))}"/><translate value="{vec(c)}"/>'
        if '<transform name="to_world">' in sx:
            sx = sx.replace("</transform>", place + "</transform>", 1)
        else:
            sx = sx.replace(inner, f'<transform name="to_world">{place}</transform>{inner}' if inner else "", 1) \
                if inner else sx.replace("</shape>", f'<transform name="to_world">{place}</transform></shape>')
        parts.append(sx)
    em = rand_emitters(rng, features)
    if not em and not have_light:
        em = ['<emitter type="constant"><rgb name="radiance" value="0.5"/></emitter>']
    return parts + em


def render_mitsuba(path, spp, seed):
    mi = mitsuba()
    scene = mi.load_file(str(path))
    return np.array(mi.render(scene, spp=spp, seed=seed), dtype=np.float64)[..., :3]


def read_image(path):
    mi = mitsuba()
    return np.array(mi.Bitmap(str(path)), dtype=np.float64)[..., :3]


def render_delight(path, out, spp, depth, seed=7):
    r = subprocess.run(["nice", "-n", "10", str(DELIGHT), "render", str(path), "-o", str(out), "--spp", str(spp),
                        "--max-depth", str(depth), "--seed", str(seed), "-q", "--threads", "2"],
                       capture_output=True, text=True)
    if r.returncode != 0:
        return None, r.stderr.strip()
    return read_image(out), r.stderr.strip()


def tiles(img, t=8):
    h, w, c = img.shape
    hh, ww = h // t * t, w // t * t
    return img[:hh, :ww].reshape(hh // t, t, ww // t, t, c).mean(axis=(1, 3))


def compare_images(ours, a, b):
    """z-scores of delight against the mean of two Mitsuba renders a, b, per channel and per tile."""
    ref = 0.5 * (a + b)
    var_px = 0.5 * (a - b) ** 2  # one render's per-pixel variance, estimated
    res = {}
    n = a.shape[0] * a.shape[1]
    var_mean = var_px.sum(axis=(0, 1)) / n ** 2
    sig = np.sqrt(var_mean * 1.5) + 1e-6 * np.abs(ref.mean(axis=(0, 1)))
    res["mean_ours"] = ours.mean(axis=(0, 1))
    res["mean_ref"] = ref.mean(axis=(0, 1))
    res["z_mean"] = (res["mean_ours"] - res["mean_ref"]) / sig
    to, tr = tiles(ours), tiles(ref)
    tv = tiles(var_px) / 64.0
    tsig = np.sqrt(tv * 1.5) + 1e-4 * max(float(ref.mean()), 1e-6)
    z = (to - tr) / tsig
    res["z_tile"] = float(np.abs(z).max())
    rel = np.abs(to - tr) / (np.abs(tr) + 0.02 * max(float(ref.mean()), 1e-6))
    # a tile is off when both its z and its relative error are large (fireflies give large z alone)
    bad = (np.abs(z) > 6) & (rel > 0.05)
    res["bad_tiles"] = int(bad.any(axis=2).sum())
    res["n_tiles"] = int(z.shape[0] * z.shape[1])
    res["rel_tile_max"] = float(rel.max())
    return res


def check_image(path, spp, depth, seed_a=1, seed_b=2, verbose=False):
    out = path.with_suffix(".delight.exr")
    ours, err = render_delight(path, out, spp, depth)
    try:
        a = render_mitsuba(path, spp, seed_a)
        b = render_mitsuba(path, spp, seed_b)
    except Exception as e:  # noqa: BLE001
        return {"error": f"mitsuba: {str(e).splitlines()[0]}; delight: {'ok' if ours is not None else err}"}
    if ours is None:
        return {"error": f"delight: {err}"}
    if ours.shape != a.shape:
        return {"error": f"image size: delight {ours.shape}, mitsuba {a.shape}"}
    mi = mitsuba()
    mi.Bitmap(np.float32(0.5 * (a + b))).write(str(path.with_suffix(".mitsuba.exr")))
    r = compare_images(ours, a, b)
    r["ok"] = r["bad_tiles"] == 0 and not np.any(np.abs(r["z_mean"]) >= 6)
    return r


def run_images(args):
    rng = np.random.default_rng(args.seed)
    features = set(args.features.split(",")) if args.features else ALL_FEATURES
    folder = WORK / "images" / ("+".join(sorted(features)) + ("-" + args.shapes.replace(",", "+") if args.shapes else ""))
    folder.mkdir(parents=True, exist_ok=True)
    shape_types = args.shapes.split(",") if args.shapes else None
    fails = 0
    for it in range(args.n):
        parts = rand_image_scene(rng, folder, args.spp, features, shape_types)
        sensor = rand_sensor(rng, args.spp, features)
        xml = (f'<scene version="3.0.0"><integrator type="path"><integer name="max_depth" value="{args.depth}"/>'
               f'</integrator>{sensor}' + "".join(parts) + "</scene>")
        path = folder / f"i{args.seed}_{it}.xml"
        path.write_text(xml)
        r = check_image(path, args.spp, args.depth)
        if "error" in r:
            print(f"[{path.name}] {r['error']}")
            fails += 1
            continue
        status = "ok " if r["ok"] else "BAD"
        fails += 0 if r["ok"] else 1
        print(f"[{path}] {status} mean ours {np.round(r['mean_ours'], 4)} ref {np.round(r['mean_ref'], 4)} "
              f"z {np.round(r['z_mean'], 1)}; tiles: max|z| {r['z_tile']:.1f}, max rel {r['rel_tile_max']:.3f}, "
              f"bad {r['bad_tiles']}/{r['n_tiles']}", flush=True)
    print(f"{fails} failures in {args.n} scenes")
    return 1 if fails else 0


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    g = sub.add_parser("geometry")
    g.add_argument("--n", type=int, default=100)
    g.add_argument("--seed", type=int, default=1)
    im = sub.add_parser("images")
    im.add_argument("--n", type=int, default=10)
    im.add_argument("--seed", type=int, default=1)
    im.add_argument("--spp", type=int, default=256)
    im.add_argument("--depth", type=int, default=2)
    im.add_argument("--features", default="", help="comma-separated subset of: " + ",".join(sorted(ALL_FEATURES)))
    im.add_argument("--shapes", default="", help="comma-separated shape types (default: all)")
    one = sub.add_parser("one-image")
    one.add_argument("scene")
    one.add_argument("--spp", type=int, default=256)
    one.add_argument("--depth", type=int, default=2)
    args = ap.parse_args()
    if args.cmd == "geometry":
        return run_geometry(args)
    if args.cmd == "images":
        return run_images(args)
    if args.cmd == "one-image":
        r = check_image(Path(args.scene), args.spp, args.depth)
        print(r)
        return 0 if r.get("ok") else 1
    return 2


if __name__ == "__main__":
    sys.exit(main())
