#!/usr/bin/env python3
"""Scale benchmark (issue 7): a generated wavy height field of N triangles inside an open box of
four walls, lit by an area light, seen by K sensors of R×R pixels placed on a ring; the views are
rendered by delight itself (their content only has to be consistent: this measures time and
memory), then `delight recover` is timed (wall, CPU, peak RSS, stage timings of report.json).

    python3 bench/scale.py [--triangles N]... [--views K]... [--res R]... [--texture-size S]
                           [--spp 2] [--delight build/delight] [--out out/bench-scale]

Every combination of the given values is run; results go to bench/scale_latest.json.
Target: 1M triangles, 32 views of 512² in <= 10 minutes and <= 8 GB.
"""
import argparse
import itertools
import json
import math
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def height_field(path: Path, triangles: int):
    n = max(2, int(math.sqrt(triangles / 2)))
    xs = np.linspace(-1, 1, n + 1)
    X, Y = np.meshgrid(xs, xs)
    Z = 0.08 * np.sin(6 * X) * np.cos(5 * Y) + 0.04 * np.sin(17 * X + 3 * Y)
    v = np.stack([X.ravel(), Y.ravel(), Z.ravel()], 1)
    idx = np.arange((n + 1) * (n + 1)).reshape(n + 1, n + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    f = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)]) + 1
    with open(path, "w") as fh:
        fh.write("".join(f"v {x:.6f} {y:.6f} {z:.6f}\n" for x, y, z in v))
        fh.write("".join(f"f {i} {j} {k}\n" for i, j, k in f))
    return 2 * n * n


def scene_xml(mesh: Path, views: int, res: int) -> str:
    s = ['<scene version="3.0.0">', '<integrator type="path"><integer name="max_depth" value="3"/></integrator>',
         f'<shape type="obj" id="terrain"><string name="filename" value="{mesh}"/>'
         '<bsdf type="diffuse"><rgb name="reflectance" value="0.6, 0.5, 0.4"/></bsdf></shape>']
    walls = [("wall_n", "0, 1.2, 0.5", "-90, 1, 0, 0"), ("wall_s", "0, -1.2, 0.5", "90, 1, 0, 0"),
             ("wall_e", "1.2, 0, 0.5", "-90, 0, 1, 0"), ("wall_w", "-1.2, 0, 0.5", "90, 0, 1, 0")]
    for wid, t, r in walls:
        ang, *axis = r.split(", ")
        s.append(f'<shape type="rectangle" id="{wid}"><transform name="to_world"><scale value="1.2, 0.6, 1"/>'
                 f'<rotate x="{axis[0]}" y="{axis[1]}" z="{axis[2]}" angle="{ang}"/><translate value="{t}"/></transform>'
                 '<bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf></shape>')
    s.append('<shape type="rectangle" id="light"><transform name="to_world"><scale value="0.4"/>'
             '<rotate x="1" angle="180"/><translate value="0.2, 0.1, 1.6"/></transform>'
             '<emitter type="area"><rgb name="radiance" value="12"/></emitter></shape>')
    for k in range(views):
        ang = 2 * math.pi * k / views
        h = 0.7 + 0.5 * ((k * 7) % views) / views
        o = (1.05 * math.cos(ang), 1.05 * math.sin(ang), h)
        s.append(f'<sensor type="perspective" id="cam{k}"><float name="fov" value="70"/>'
                 f'<transform name="to_world"><lookat origin="{o[0]:.4f}, {o[1]:.4f}, {o[2]:.4f}" target="0, 0, 0" up="0, 0, 1"/>'
                 f'</transform><film type="hdrfilm"><integer name="width" value="{res}"/><integer name="height" value="{res}"/>'
                 '<rfilter type="box"/></film></sensor>')
    s.append("</scene>")
    return "\n".join(s) + "\n"


def timed(cmd):
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime
    if p.returncode != 0:
        raise SystemExit(f"failed ({p.returncode}): {' '.join(cmd)}\n{p.stderr[-2000:]}")
    return wall, cpu, after.ru_maxrss / 1024.0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--triangles", type=int, action="append")
    ap.add_argument("--views", type=int, action="append")
    ap.add_argument("--res", type=int, action="append")
    ap.add_argument("--texture-size", type=int, default=0, help="0: automatic (the paper's rule)")
    ap.add_argument("--spp", type=int, default=2)
    ap.add_argument("--delight", default=str(ROOT / "build" / "delight"))
    ap.add_argument("--out", default=str(ROOT / "out" / "bench-scale"))
    a = ap.parse_args()
    tris, views, ress = a.triangles or [1_000_000], a.views or [32], a.res or [512]
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    results = []
    for n, k, r in itertools.product(tris, views, ress):
        d = out / f"t{n}_v{k}_r{r}"
        d.mkdir(parents=True, exist_ok=True)
        mesh = d / "terrain.obj"
        real = height_field(mesh, n)
        (d / "scene.xml").write_text(scene_xml(mesh.resolve(), k, r))
        rw, rc, _ = timed([a.delight, "render", str(d / "scene.xml"), "-o", str(d / "views"), "--spp", str(a.spp), "-q"])
        cmd = [a.delight, "recover", str(d / "scene.xml"), "--images", str(d / "views"), "-o", str(d / "recovered"), "--force", "-q"]
        if a.texture_size:
            cmd += ["--texture-size", str(a.texture_size)]
        wall, cpu, rss = timed(cmd)
        rep = json.loads((d / "recovered" / "report.json").read_text())
        texels = sum(s["texels"] for s in rep["shapes"].values())
        row = {"triangles": real, "views": k, "res": r, "texels": texels, "wall_s": wall, "cpu_s": cpu, "max_rss_mb": rss,
               "timings": rep["timings"], "rays": rep["rays"], "render_inputs_s": rw,
               "terrain_texture": rep["shapes"].get("terrain", {}).get("texture_size")}
        results.append(row)
        print(f"{real} triangles, {k} views {r}²: {texels} texels (terrain {row['terrain_texture']}²), recover wall {wall:.1f} s, "
              f"cpu {cpu:.1f} s, peak {rss:.0f} MB; stages " + ", ".join(f"{s} {v:.1f}" for s, v in rep["timings"].items()),
              flush=True)
    (ROOT / "bench" / "scale_latest.json").write_text(json.dumps(
        {"date": time.strftime("%Y-%m-%d"), "cores": os.cpu_count(), "results": results}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
