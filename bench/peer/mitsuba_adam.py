#!/usr/bin/env python3
"""The peer benchmark (issue 7): delight against Mitsuba 3's differentiable rendering on the same
scene, views and albedo error measure.

    .venv/bin/python bench/peer/mitsuba_adam.py [--delight /work/main/build/delight]
        [--dataset datasets/cbox] [--views ID,ID,...] [--out out/peer] [--budget 1320]
        [--budget-cpu 0] [--spp 4] [--lr 0.3] [--eval-every 5] [--start 0.5] [--reuse-delight] [--no-write]

1. delight: `delight recover DATASET/scene.xml --images EMPTY --image ID=DATASET/views/ID.exr ...
   -o OUT/delight --force`, then `delight evaluate OUT/delight --truth DATASET/truth.xml --no-render`.
   Wall and CPU time (user + sys of the child, RUSAGE_CHILDREN) of `recover` alone; the albedo
   error = evaluation.json albedo.observed.mean (and p95): mean relative error |rho - rho_true| /
   rho_true over the texels some camera saw (hole-filled texels are not counted).
2. Mitsuba 3 (llvm_ad_rgb): OUT/delight/scene.xml loaded as it is (same meshes, atlas uvs, texture
   sizes), every non-emitter reflectance bitmap replaced by a constant START (0.5 grey), the `prb`
   integrator with the dataset scene's max_depth, the same views, the same input EXRs as
   references. mi.ad.Adam(lr) over every such `<shape>.bsdf.reflectance.data`, one step per
   iteration on the MSE image loss summed over all views (each view rendered at SPP with a fresh
   seed, its backward pass accumulated), textures clipped to [0, 1] after each step.
3. Every EVAL_EVERY iterations (and at the end) the textures are written as float EXR over
   OUT/mitsuba/textures/<id>.exr, OUT/mitsuba being a copy of OUT/delight (everything else as delight
   wrote it: atlas meshes, coverage maps), and `delight evaluate OUT/mitsuba --truth ... --no-render`
   gives the same error measure. Mitsuba's clock (wall and CPU, RUSAGE_SELF, Dr.Jit's threads
   included) counts import, scene load and the iterations; writing textures and evaluating do not
   count.
4. Stops when Mitsuba's mean observed error <= delight's, or when Mitsuba's clock passes BUDGET
   seconds of wall time (or BUDGET_CPU CPU seconds); prints and writes bench/peer/latest.json and latest.md (--no-write: only
   OUT/peer.json).

Mitsuba runs in this process after delight (tools/mitsuba_env.configure() picks libLLVM 19 first;
15 and 16 abort the process). Standard library + numpy + mitsuba.
"""
import argparse
import datetime as _dt
import json
import os
import platform
import resource
import shutil
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))
import mitsuba_env  # noqa: E402

DEFAULT_VIEWS = ["view_front", "view_top", "view_front_left", "view_front_right", "view_back_left",
                 "view_back_right", "view_up", "view_low_back"]


def cpu_self():
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def cpu_children():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run_timed(cmd, log_path):
    """Runs cmd, its output to log_path; returns (wall s, cpu s of the child)."""
    c0, t0 = cpu_children(), time.perf_counter()
    with open(log_path, "w") as log:
        proc = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, cwd=ROOT)
    wall, cpu = time.perf_counter() - t0, cpu_children() - c0
    if proc.returncode != 0:
        tail = Path(log_path).read_text().strip().splitlines()[-5:]
        raise SystemExit(f"failed (exit {proc.returncode}): {' '.join(map(str, cmd))}\n" + "\n".join(tail))
    return wall, cpu


def albedo_error(delight, out_dir, truth, log_path):
    """`delight evaluate OUT --truth TRUTH --no-render` -> (mean, p95, texels, per-shape means, wall s)."""
    wall, _ = run_timed([delight, "evaluate", str(out_dir), "--truth", str(truth), "--no-render", "-q"], log_path)
    ev = json.loads((Path(out_dir) / "evaluation.json").read_text())
    obs = ev["albedo"]["observed"]
    shapes = {k: v["albedo"]["observed"]["mean"] for k, v in ev.get("shapes", {}).items()}
    return obs["mean"], obs["p95"], obs["texels"], shapes, wall


def scene_max_depth(scene_xml: Path) -> int:
    """The integrator's max_depth of a Mitsuba scene file, resolving a $name <default>."""
    root = ET.parse(scene_xml).getroot()
    defaults = {d.get("name"): d.get("value") for d in root.findall("default")}
    integ = root.find("integrator")
    if integ is None:
        return -1
    for child in integ:
        if child.get("name") == "max_depth":
            v = child.get("value", "-1")
            if v.startswith("$"):
                v = defaults.get(v[1:], "-1")
            return int(v)
    return -1


def machine():
    cpu = ""
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        for line in out.splitlines():
            if line.startswith("Model name"):
                cpu = line.split(":", 1)[1].strip()
    except OSError:
        pass
    return {"host": platform.node(), "cpu": cpu, "cores": os.cpu_count(), "system": platform.platform(),
            "load_avg_at_start": list(os.getloadavg())}


def git_commit():
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                              cwd=ROOT).stdout.strip()
    except OSError:
        return ""


def pct(x):
    return "n/a" if x is None else f"{100 * x:.2f} %"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--delight", default="/work/main/build/delight")
    ap.add_argument("--dataset", default="datasets/cbox")
    ap.add_argument("--views", default=",".join(DEFAULT_VIEWS), help="comma-separated sensor ids")
    ap.add_argument("--out", default="out/peer")
    ap.add_argument("--budget", type=float, default=1320.0, help="Mitsuba wall seconds at most (default 1320)")
    ap.add_argument("--budget-cpu", type=float, default=0.0,
                    help="also stop when Mitsuba's CPU seconds pass this (0: no CPU budget)")
    ap.add_argument("--spp", type=int, default=4, help="samples per pixel of each view's render per iteration")
    ap.add_argument("--lr", type=float, default=0.3, help="Adam learning rate (0.3: best of a 12-iteration trial, README)")
    ap.add_argument("--eval-every", type=int, default=5, help="evaluate every K iterations")
    ap.add_argument("--max-iterations", type=int, default=0, help="stop after this many (0: no limit)")
    ap.add_argument("--start", type=float, default=0.5, help="constant start value of every texture")
    ap.add_argument("--max-depth", type=int, default=None, help="default: the dataset scene's integrator")
    ap.add_argument("--threads", type=int, default=0, help="delight --threads (0: all cores)")
    ap.add_argument("--reuse-delight", action="store_true",
                    help="use OUT/delight and OUT/delight.json from an earlier run (for trials)")
    ap.add_argument("--no-write", action="store_true", help="do not write bench/peer/latest.{json,md}")
    a = ap.parse_args(argv)

    dataset = (ROOT / a.dataset).resolve()
    views = [v for v in a.views.split(",") if v]
    out = (ROOT / a.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    truth = dataset / "truth.xml"
    delight = a.delight
    meta = {"date": _dt.datetime.now().isoformat(timespec="seconds"), "machine": machine(), "commit": git_commit(),
            "dataset": str(dataset.relative_to(ROOT)) if dataset.is_relative_to(ROOT) else str(dataset),
            "views": views, "delight_binary": delight, "argv": sys.argv[1:]}
    print(f"machine: {meta['machine']['cpu']}, {meta['machine']['cores']} cores, load {meta['machine']['load_avg_at_start']}")

    # ---------------------------------------------------------------- 1. delight
    d_out = out / "delight"
    d_json = out / "delight.json"
    if a.reuse_delight and d_json.is_file():
        d = json.loads(d_json.read_text())
        print(f"delight (reused {d_json}): {d['wall_s']:.1f} s wall, {d['cpu_s']:.1f} s CPU, "
              f"error {pct(d['mean'])} (p95 {pct(d['p95'])})")
    else:
        empty = out / "empty-images"
        if empty.exists():
            shutil.rmtree(empty)
        empty.mkdir()
        cmd = [delight, "recover", str(dataset / "scene.xml"), "--images", str(empty)]
        for v in views:
            cmd += ["--image", f"{v}={dataset / 'views' / (v + '.exr')}"]
        cmd += ["-o", str(d_out), "--force", "--threads", str(a.threads)]
        print("delight:", " ".join(cmd))
        wall, cpu = run_timed(cmd, out / "delight-recover.log")
        mean, p95, texels, shapes, ev_wall = albedo_error(delight, d_out, truth, out / "delight-evaluate.log")
        report = json.loads((d_out / "report.json").read_text())
        sizes = {k: v.get("texture_size") for k, v in report.get("shapes", {}).items()}
        d = {"wall_s": wall, "cpu_s": cpu, "mean": mean, "p95": p95, "texels": texels, "shapes": shapes,
             "texture_sizes": sizes, "command": cmd, "evaluate_wall_s": ev_wall}
        d_json.write_text(json.dumps(d, indent=1))
        print(f"delight: {wall:.1f} s wall, {cpu:.1f} s CPU, error {pct(mean)} (p95 {pct(p95)}), "
              f"{texels} observed texels, textures {sizes}")

    # ---------------------------------------------------------------- 2. Mitsuba
    m_out = out / "mitsuba"
    if m_out.exists():
        shutil.rmtree(m_out)
    shutil.copytree(d_out, m_out, ignore=shutil.ignore_patterns("evaluation.json", "eval"))
    max_depth = a.max_depth if a.max_depth is not None else scene_max_depth(dataset / "scene.xml")

    t_start, c_start = time.perf_counter(), cpu_self()
    excluded_wall, excluded_cpu = 0.0, 0.0   # texture writing + evaluation, not Mitsuba's time

    def clock():
        return time.perf_counter() - t_start - excluded_wall, cpu_self() - c_start - excluded_cpu

    lib = mitsuba_env.configure()
    import numpy as np
    import mitsuba as mi
    mi.set_variant("llvm_ad_rgb")
    import drjit as dr

    scene = mi.load_file(str(m_out / "scene.xml"))
    params = mi.traverse(scene)
    sensors = {s.id(): i for i, s in enumerate(scene.sensors())}
    missing = [v for v in views if v not in sensors]
    if missing:
        raise SystemExit(f"views not in the recovered scene: {missing}")
    emitters = {s.id() for s in scene.shapes() if s.emitter() is not None}
    keys = [k for k in params.keys() if k.endswith(".bsdf.reflectance.data") and k.split(".")[0] not in emitters]
    if not keys:
        raise SystemExit("no reflectance bitmaps in the recovered scene")
    refs = []
    for v in views:
        ref = np.array(mi.Bitmap(str(dataset / "views" / (v + ".exr"))), dtype=np.float32)[:, :, :3]
        refs.append(mi.TensorXf(np.ascontiguousarray(ref)))
    integrator = mi.load_dict({"type": "prb", "max_depth": max_depth})
    opt = mi.ad.Adam(lr=a.lr)
    tex_shapes = {}
    for k in keys:
        shp = tuple(params[k].shape)
        tex_shapes[k] = shp
        opt[k] = dr.full(mi.TensorXf, a.start, shp)
    params.update(opt)
    load_wall, load_cpu = clock()
    print(f"Mitsuba {mi.__version__} {mi.variant()} (libLLVM {lib}), prb max_depth {max_depth}, spp {a.spp}, "
          f"lr {a.lr}, start {a.start}; {len(keys)} textures "
          f"{ {k.split('.')[0]: s[0] for k, s in tex_shapes.items()} }; loaded in {load_wall:.1f} s")

    def write_textures():
        for k in keys:
            arr = np.array(params[k], dtype=np.float32).reshape(tex_shapes[k])
            mi.Bitmap(arr, mi.Bitmap.PixelFormat.RGB).write(str(m_out / "textures" / (k.split(".")[0] + ".exr")))

    curve = []
    reached = None
    it = 0
    last_loss = None

    def checkpoint():
        nonlocal excluded_wall, excluded_cpu, reached
        w, c = clock()
        e0, ec0 = time.perf_counter(), cpu_self()
        write_textures()
        mean, p95, texels, shapes, _ = albedo_error(delight, m_out, truth, out / "mitsuba-evaluate.log")
        excluded_wall += time.perf_counter() - e0
        excluded_cpu += cpu_self() - ec0
        row = {"iteration": it, "wall_s": w, "cpu_s": c, "mean": mean, "p95": p95, "loss": last_loss,
               "texels": texels, "shapes": shapes}
        curve.append(row)
        print(f"  it {it:5d}  {w:7.1f} s wall  {c:7.1f} s CPU  error {pct(mean)}  p95 {pct(p95)}  "
              f"loss {last_loss if last_loss is None else f'{last_loss:.4g}'}", flush=True)
        if reached is None and mean <= d["mean"]:
            reached = row
        (out / "mitsuba-curve.json").write_text(json.dumps(curve, indent=1))

    checkpoint()  # iteration 0: the constant start
    while True:
        total = 0.0
        for vi, v in enumerate(views):
            img = mi.render(scene, params, sensor=sensors[v], integrator=integrator, spp=a.spp,
                            seed=it * len(views) + vi)
            loss = dr.mean(dr.square(img - refs[vi]), axis=None)
            dr.backward(loss)
            total += float(np.array(loss).ravel()[0])
        opt.step()
        for k in keys:
            opt[k] = dr.clip(opt[k], 0.0, 1.0)
        params.update(opt)
        it += 1
        last_loss = total
        w, c = clock()
        done = (w >= a.budget) or (a.budget_cpu > 0 and c >= a.budget_cpu) or (a.max_iterations and it >= a.max_iterations)
        if it % a.eval_every == 0 or done:
            checkpoint()
            if reached is not None:
                break
        if done:
            break
        if it == 1:
            print(f"  first iteration done at {w:.1f} s wall (JIT compilation included)", flush=True)

    final = curve[-1]
    best = min(curve, key=lambda r: r["mean"])
    m = {"variant": mi.variant(), "mitsuba": mi.__version__, "libllvm": lib, "integrator": "prb",
         "max_depth": max_depth, "spp": a.spp, "lr": a.lr, "start": a.start, "eval_every": a.eval_every,
         "budget_s": a.budget, "budget_cpu_s": a.budget_cpu, "iterations": it, "load_wall_s": load_wall, "load_cpu_s": load_cpu,
         "texture_sizes": {k.split(".")[0]: list(s) for k, s in tex_shapes.items()},
         "excluded_wall_s": excluded_wall, "excluded_cpu_s": excluded_cpu,
         "reached": reached, "final": final, "best": best, "curve": curve}
    res = {"meta": meta, "delight": d, "mitsuba": m}
    if reached:
        res["ratio_wall"] = reached["wall_s"] / d["wall_s"]
        res["ratio_cpu"] = reached["cpu_s"] / d["cpu_s"]
        res["ratio_is_lower_bound"] = False
        verdict = (f"Mitsuba reached delight's error ({pct(d['mean'])}) at iteration {reached['iteration']}: "
                   f"{reached['wall_s']:.1f} s wall, {reached['cpu_s']:.1f} s CPU (error {pct(reached['mean'])})")
    else:
        res["ratio_wall"] = final["wall_s"] / d["wall_s"]
        res["ratio_cpu"] = final["cpu_s"] / d["cpu_s"]
        res["ratio_is_lower_bound"] = True
        verdict = (f"Mitsuba: not reached in {final['wall_s']:.0f} s wall ({final['cpu_s']:.0f} s CPU, "
                   f"{it} iterations); error at budget {pct(final['mean'])} (p95 {pct(final['p95'])}), "
                   f"best {pct(best['mean'])} at iteration {best['iteration']}")
    bound = "≥ " if res["ratio_is_lower_bound"] else ""
    ratio = (f"ratio Mitsuba / delight at equal error: {bound}{res['ratio_wall']:.1f}× wall, "
             f"{bound}{res['ratio_cpu']:.1f}× CPU (target ≥ 20×)")
    print(f"delight: {d['wall_s']:.1f} s wall, {d['cpu_s']:.1f} s CPU, error {pct(d['mean'])} (p95 {pct(d['p95'])})")
    print(verdict)
    print(ratio)
    res["verdict"], res["ratio_text"] = verdict, ratio
    (out / "peer.json").write_text(json.dumps(res, indent=1))

    if not a.no_write:
        here = Path(__file__).resolve().parent
        (here / "latest.json").write_text(json.dumps(res, indent=1) + "\n")
        lines = [f"# Peer benchmark: delight vs Mitsuba 3 differentiable rendering ({meta['date']})", "",
                 f"Machine: {meta['machine']['cpu']}, {meta['machine']['cores']} cores, {meta['machine']['system']} "
                 f"(load average at start {', '.join(f'{x:.2f}' for x in meta['machine']['load_avg_at_start'])}); "
                 f"commit {meta['commit']}; dataset {meta['dataset']}, {len(views)} views: {', '.join(views)}.", "",
                 f"Command: `.venv/bin/python {' '.join(['bench/peer/mitsuba_adam.py'] + meta['argv'])}`", "",
                 f"- delight recover: {d['wall_s']:.1f} s wall, {d['cpu_s']:.1f} s CPU; albedo error (observed texels) "
                 f"mean {pct(d['mean'])}, p95 {pct(d['p95'])}; textures {d.get('texture_sizes')}",
                 f"- Mitsuba {m['mitsuba']} {m['variant']}, prb max_depth {max_depth}, Adam lr {a.lr}, {a.spp} spp per view "
                 f"per iteration, start {a.start} grey, clip [0, 1]; scene load {load_wall:.1f} s",
                 f"- {verdict}", f"- {ratio}",
                 f"- Error = delight evaluate's albedo.observed: mean relative error |rho - rho_true| / rho_true over "
                 f"R, G, B of the {d['texels']} texels some camera saw (hole-filled texels excluded), the same texels "
                 f"and the same measure for both. Mitsuba's clock excludes writing textures and evaluating "
                 f"({excluded_wall:.0f} s wall).", "",
                 "| iteration | wall s | CPU s | mean error | p95 | loss (sum of view MSEs) |", "|---|---|---|---|---|---|"]
        for r in curve:
            loss_txt = "" if r["loss"] is None else f"{r['loss']:.4g}"
            lines.append(f"| {r['iteration']} | {r['wall_s']:.1f} | {r['cpu_s']:.1f} | {pct(r['mean'])} | {pct(r['p95'])} | "
                         f"{loss_txt} |")
        (here / "latest.md").write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
