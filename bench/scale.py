#!/usr/bin/env python3
"""Scale benchmark (issue 7): a generated wavy height field of N triangles inside an open box of
four walls, lit by an area light, seen by K sensors of R×R pixels placed on a ring; the views are
rendered by delight itself (their content only has to be consistent: this measures time and
memory), then `delight recover` is timed (wall, CPU, peak RSS, stage timings of report.json).

    python3 bench/scale.py [--triangles N]... [--views K]... [--res R]... [--texture-size S]...
                           [--study] [--point N:K:R[:S]]... [--spp 2] [--reuse]
                           [--delight build/delight] [--out out/bench-scale]

Every combination of the given values is run (S = 0: the adaptive size, the paper's rule). With
--study, the first value of each list is the base and every other value is run with the rest at
the base (how time grows with each factor alone); --point adds single runs (e.g. the target).
--reuse keeps a mesh and views already rendered for the same N, K and R. All runs go to
bench/scale_latest.json and a table is printed (stage wall times of report.json, the recover's
wall and CPU seconds — user + sys — and its peak RSS).
Target: 1M triangles, 32 views of 512² in <= 10 minutes and <= 8 GB.

    python3 bench/scale.py --study --triangles 250000 --triangles 500000 --triangles 1000000 \
        --views 32 --views 8 --views 16 --res 512 --texture-size 0 --texture-size 512 --texture-size 1024
"""
import argparse
import itertools
import json
import math
import os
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
    """Wall s, CPU s (user + sys) and peak RSS (MB) of this one child (os.wait4: not the maximum
    over every child so far, which would count the renderer's peak too)."""
    t0 = time.perf_counter()
    with open(os.devnull, "w") as null:
        p = subprocess.Popen(cmd, stdout=null, stderr=subprocess.PIPE, text=True)
        err = p.stderr.read()
        _, status, ru = os.wait4(p.pid, 0)
    p.returncode = os.waitstatus_to_exitcode(status)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise SystemExit(f"failed ({p.returncode}): {' '.join(cmd)}\n{err[-2000:]}")
    return wall, ru.ru_utime + ru.ru_stime, ru.ru_maxrss / 1024.0


STAGES = ["load", "bvh", "atlas", "bake", "direct", "solve", "write"]


def table(results):
    head = ["triangles", "views", "res", "tex", "texels"] + STAGES + ["wall s", "CPU s", "peak MB"]
    rows = [[f"{r['triangles']}", f"{r['views']}", f"{r['res']}", str(r["texture_size"] or "auto"), f"{r['texels']}"]
            + [f"{r['timings'].get(s, 0):.1f}" for s in STAGES] + [f"{r['wall_s']:.1f}", f"{r['cpu_s']:.1f}", f"{r['max_rss_mb']:.0f}"]
            for r in results]
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(out)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--triangles", type=int, action="append")
    ap.add_argument("--views", type=int, action="append")
    ap.add_argument("--res", type=int, action="append")
    ap.add_argument("--texture-size", type=int, action="append", help="0: automatic (the paper's rule)")
    ap.add_argument("--study", action="store_true", help="the first value of each list is the base; vary one at a time")
    ap.add_argument("--point", action="append", default=[], help="an extra run N:K:R[:S]")
    ap.add_argument("--reuse", action="store_true", help="keep a mesh and views already made for the same N, K, R")
    ap.add_argument("--spp", type=int, default=2)
    ap.add_argument("--delight", default=str(ROOT / "build" / "delight"))
    ap.add_argument("--out", default=str(ROOT / "out" / "bench-scale"))
    ap.add_argument("--machine", default="", help="recorded with the results")
    a = ap.parse_args()
    tris, views, ress, sizes = a.triangles or [1_000_000], a.views or [32], a.res or [512], a.texture_size or [0]
    if a.study:
        base = (tris[0], views[0], ress[0], sizes[0])
        runs = [base]
        for i, values in enumerate([tris, views, ress, sizes]):
            for v in values[1:]:
                run = list(base)
                run[i] = v
                runs.append(tuple(run))
    else:
        runs = list(itertools.product(tris, views, ress, sizes))
    for p in a.point:
        v = [int(x) for x in p.split(":")]
        runs.append(tuple(v + [0] * (4 - len(v))))
    runs = list(dict.fromkeys(runs))  # each once, in order
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    results = []
    for n, k, r, size in runs:
        d = out / f"t{n}_v{k}_r{r}"
        d.mkdir(parents=True, exist_ok=True)
        mesh = d / "terrain.obj"
        stamp = d / "made.json"
        made = json.loads(stamp.read_text()) if a.reuse and stamp.exists() else None
        rw = None
        if made and made.get("spp") == a.spp and mesh.exists():
            real = made["triangles"]
        else:
            real = height_field(mesh, n)
            (d / "scene.xml").write_text(scene_xml(mesh.resolve(), k, r))
            rw, _, _ = timed([a.delight, "render", str(d / "scene.xml"), "-o", str(d / "views"), "--spp", str(a.spp), "-q"])
            stamp.write_text(json.dumps({"triangles": real, "spp": a.spp, "render_s": rw}))
        rec = d / (f"recovered_s{size}" if size else "recovered")
        cmd = [a.delight, "recover", str(d / "scene.xml"), "--images", str(d / "views"), "-o", str(rec), "--force", "-q"]
        if size:
            cmd += ["--texture-size", str(size)]
        wall, cpu, rss = timed(cmd)
        rep = json.loads((rec / "report.json").read_text())
        texels = sum(s["texels"] for s in rep["shapes"].values())
        row = {"triangles": real, "views": k, "res": r, "texture_size": size, "texels": texels, "wall_s": wall, "cpu_s": cpu,
               "max_rss_mb": rss, "timings": rep["timings"], "rays": rep["rays"], "render_inputs_s": rw,
               "terrain_texture": rep["shapes"].get("terrain", {}).get("texture_size")}
        results.append(row)
        print(f"{real} triangles, {k} views {r}², texture {size or 'auto'}: {texels} texels (terrain {row['terrain_texture']}²), "
              f"recover wall {wall:.1f} s, cpu {cpu:.1f} s, peak {rss:.0f} MB; stages "
              + ", ".join(f"{s} {v:.1f}" for s, v in rep["timings"].items()), flush=True)
        # Written after every run: a long study that stops early keeps what it measured.
        (ROOT / "bench" / "scale_latest.json").write_text(json.dumps(
            {"date": time.strftime("%Y-%m-%d"), "cores": os.cpu_count(), "machine": a.machine,
             "command": " ".join(sys.argv), "results": results}, indent=1) + "\n")
    print(table(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
