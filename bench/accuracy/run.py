#!/usr/bin/env python3
"""Accuracy benchmark: every dataset x solver, `delight recover` then `delight evaluate`, one table.

    python3 bench/accuracy/run.py [--delight build/delight] [--dataset NAME]... [--solver S]...
                                  [--photons N] [--iterations N] [--seed N] [--texture-size N]
                                  [--quick] [--out out/bench-accuracy] [--results bench/accuracy/latest]
                                  [--tabulate-only] [--dry-run] [--recover-arg=ARG]... [--evaluate-arg=ARG]...
    python3 bench/accuracy/run.py --gate bench/accuracy/ci_thresholds.json        # the CI gate
    python3 bench/accuracy/run.py --calibrate bench/accuracy/ci_thresholds.json --seeds 0 1 2

For every dataset datasets/<name>/ (truth.xml, scene.xml, views/) and solver S it runs

    delight recover datasets/<name>/scene.xml --images VIEWS -o OUT/<name>/<S> --solver S --force SETTINGS
    delight evaluate OUT/<name>/<S> --truth datasets/<name>/truth.xml --images VIEWS [--seed N]

reads OUT/<name>/<S>/evaluation.json and OUT/<name>/<S>/report.json, prints one table and writes
it to RESULTS.json and RESULTS.md (default bench/accuracy/latest.*; with the date, the machine, the
delight version, the git commit and every command). Standard library only.

Solvers: gather, fixed-point, paper; "paper-1e8" (any NAME-<photons>) is the paper's solver with
that many photons per pass, in its own folder OUT/<name>/paper-1e8. SETTINGS per solver:
    full run:  gather: none; fixed-point: --iterations 2; paper: --photons 1e7 --iterations 5
    --quick:   gather: none; fixed-point and paper: --photons 1e6 --iterations 3
--photons / --iterations replace those (not for gather), --seed and --texture-size are added, then
every --recover-arg. --quick (CI): every other view of each dataset, at most QUICK_VIEWS (a folder of
links under OUT/<name>/views-quick/; recover and evaluate use only the sensors with an image there).
Outputs: OUT (default out/bench-accuracy, with --quick/--gate/--calibrate out/bench-accuracy/quick);
the table: RESULTS.json/.md (default bench/accuracy/latest; with --quick OUT/results).
--tabulate-only: run nothing, tabulate what OUT already holds (combinations without a folder are
left out). Exit status 1 when a run failed (the table is written anyway, "n/a" where a number is
missing).

THE CI GATE (--gate FILE): runs the reduced benchmark FILE["run"] describes (datasets, solvers,
quick, recover and evaluate arguments; --recover-arg/--evaluate-arg/--seed on the command line are
added) and compares every metric of FILE["thresholds"]["<dataset>/<solver>"] with its "threshold":
exit 1 when any value is above its threshold or missing, 77 when a dataset is missing, else 0.
--calibrate FILE --seeds A B C: runs the same reduced benchmark once per seed and writes FILE with
the measured values, their spread and the thresholds (THRESHOLD_RULE).

JSON LAYOUTS READ (every field optional; a missing one prints "n/a")
=====================================================================
OUT/report.json (`delight recover`, src/pipeline/recover.cpp):
    {"solver": ..., "options": {"iterations", "photons", "seed", "texture_size", ...},
     "iterations": [{"iteration", "mean_rel_L_error", "max_rel_L_error", "rho_change", "seconds", "rays"}, ...],
     "rays": int, "direct_rays": int, "timings": {"total": s, ...}, "shapes": {...}}
  Read here: iterations[-1].max_rel_L_error (the paper's error: max over texels of |Y_obs - Y_render| / Y_obs,
  for the paper's solver measured with rho_k before that pass's correction, quartile outliers excluded;
  for gather it is ~0 by construction), the number of passes (gather: 1), timings.total, rays, options.
OUT/evaluation.json (`delight evaluate`; layout at the top of include/delight/eval/evaluate.h):
    "albedo": {"observed"|"filled": {"texels", "mean", "p95", "max", ...}}   (relative, mean over R, G, B)
    "rerender": {"mean_rel_error", "block_rel_error", "noise_rel_error", "block_noise_rel_error", "bias", "psnr"}
    "regions": [{"view", "shape"|"rect", "rel_mean_luminance", "dx", "dy", ...}]
    "seconds"
  Without the "albedo" summary the table aggregates "shapes" (texel-weighted mean, largest p95 and max).
"""
import argparse
import datetime as _dt
import json
import math
import os
import platform
import re
import shlex
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
DATASETS = ["cbox", "cbox-blue-ceiling", "cbox-picture", "cbox-colour-light", "room-lights"]
SOLVERS = ["gather", "fixed-point", "paper"]
FULL_SETTINGS = {"gather": [], "fixed-point": ["--iterations", "2"], "paper": ["--photons", "1e7", "--iterations", "5"]}
QUICK_SETTINGS = {"gather": [], "fixed-point": ["--photons", "1e6", "--iterations", "3"],
                  "paper": ["--photons", "1e6", "--iterations", "3"]}
QUICK_VIEWS = 6
# What --gate / --calibrate run when FILE has no "run" (the file's own "run" wins).
GATE_RUN = {"datasets": ["cbox", "cbox-picture"], "solvers": ["gather"], "quick": True,
            "recover_args": ["--texture-size", "128"], "evaluate_args": ["--spp", "16"]}
GATE_METRICS = ["albedo_obs_mean", "albedo_obs_p95", "shape_bias_abs", "albedo_fill_mean", "rerender_rel", "rerender_block",
                "region_dY", "region_dxy"]
GATE_REL_MARGIN = 0.15
GATE_SPREAD_FACTOR = 3.0
THRESHOLD_RULE = (f"threshold = mean over the seeds + max({GATE_SPREAD_FACTOR:g} x spread, "
                  f"{GATE_REL_MARGIN:.0%} of the mean); spread = max - min over the seeds")

# The targets (observed texels, no rescaling): key, limit, what.
TARGETS = [("albedo_obs_mean", 0.01, "albedo mean"), ("albedo_obs_p95", 0.03, "albedo p95"),
           ("rerender_rel", 0.01, "re-render mean (per pixel)"), ("rerender_block", 0.01, "re-render mean (8x8 blocks)"),
           ("region_dY", 0.003, "region mean luminance"), ("region_dxy", 0.001, "region xy")]

COLUMNS = [  # key, header, format
    ("dataset", "dataset", "s"), ("solver", "solver", "s"), ("setup", "setup", "s"),
    ("albedo_obs_mean", "albedo obs mean", "pct"), ("albedo_obs_p95", "obs p95", "pct"),
    ("albedo_obs_max", "obs max", "pct"), ("shape_bias", "worst shape bias", "spct"),
    ("albedo_fill_mean", "filled mean", "pct"), ("albedo_fill_p95", "filled p95", "pct"),
    ("albedo_fill_max", "filled max", "pct"),
    ("rerender_rel", "re-render rel", "pct"), ("rerender_noise", "(render noise)", "pct"),
    ("rerender_block", "block 8x8 rel", "pct"), ("rerender_bias", "re-render bias", "spct"),
    ("region_dY", "region max abs dY", "pct"), ("region_dxy", "region max abs dxy", "f4"),
    ("paper_max_rel_L", "paper max rel L", "pct"), ("iterations", "passes", "d"),
    ("seconds", "recover s", "f1"), ("eval_seconds", "evaluate s", "f1"), ("rays", "rays", "g"),
    ("status", "status", "s"),
]


def get(d, *path):
    """d[path[0]][path[1]]..., or None where anything is missing or of the wrong kind."""
    for k in path:
        if isinstance(d, dict) and k in d:
            d = d[k]
        elif isinstance(d, list) and isinstance(k, int) and -len(d) <= k < len(d):
            d = d[k]
        else:
            return None
    return d


def num(x):
    return float(x) if isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) else None


def load_json(path: Path):
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def parse_solver(spec):
    """"paper" -> ("paper", None); "paper-1e8" -> ("paper", "1e8")."""
    if spec in SOLVERS:
        return spec, None
    m = re.fullmatch(r"(gather|fixed-point|paper)-(\d+(?:\.\d+)?(?:e\d+)?)", spec)
    if not m:
        raise argparse.ArgumentTypeError(f"unknown solver {spec!r} (gather, fixed-point, paper or NAME-<photons>)")
    return m.group(1), m.group(2)


def albedo_stats(ev, part):
    """(mean, p95, max) of the albedo error over `part` ("observed" | "filled")."""
    s = get(ev, "albedo", part)
    if isinstance(s, dict):
        return num(s.get("mean")), num(s.get("p95")), num(s.get("max"))
    shapes = get(ev, "shapes")
    if not isinstance(shapes, dict):
        return None, None, None
    means, weights, p95s, maxs = [], [], [], []
    for sh in shapes.values():
        st = get(sh, "albedo", part)
        if not isinstance(st, dict):
            continue
        w = num(st.get("texels"))
        if w == 0:
            continue
        m = num(st.get("mean"))
        if m is not None:
            means.append(m)
            weights.append(w if w is not None else 1.0)
        if num(st.get("p95")) is not None:
            p95s.append(num(st.get("p95")))
        if num(st.get("max")) is not None:
            maxs.append(num(st.get("max")))
    mean = sum(m * w for m, w in zip(means, weights)) / sum(weights) if means and sum(weights) > 0 else None
    return mean, (max(p95s) if p95s else None), (max(maxs) if maxs else None)


def region_stats(ev):
    """Worst |rel mean luminance| and worst max(|dx|, |dy|) over the regions, with their names."""
    regions = get(ev, "regions")
    if not isinstance(regions, list) or not regions:
        return {}
    best = {"region_dY": (None, None), "region_dxy": (None, None)}
    for r in regions:
        name = f"{r.get('view')}:{r.get('shape') or r.get('rect')}"
        dY = num(r.get("rel_mean_luminance"))
        dx, dy = num(r.get("dx")), num(r.get("dy"))
        if dY is not None and (best["region_dY"][0] is None or abs(dY) > best["region_dY"][0]):
            best["region_dY"] = (abs(dY), name)
        if dx is not None and dy is not None:
            d = max(abs(dx), abs(dy))
            if best["region_dxy"][0] is None or d > best["region_dxy"][0]:
                best["region_dxy"] = (d, name)
    return {"region_dY": best["region_dY"][0], "region_dY_where": best["region_dY"][1],
            "region_dxy": best["region_dxy"][0], "region_dxy_where": best["region_dxy"][1],
            "regions": len(regions)}


def shape_bias(ev):
    """The shape-mean bias (mean recovered / mean true - 1 over its observed texels, mean over R, G, B)
    of largest magnitude over the shapes, and that shape: the systematic part of the albedo error."""
    shapes = get(ev, "shapes")
    worst, where = None, None
    if isinstance(shapes, dict):
        for sid, sh in shapes.items():
            b = num(get(sh, "albedo", "observed", "ratio_bias"))
            if b is not None and (worst is None or abs(b) > abs(worst)):
                worst, where = b, sid
    return worst, where


def setup_of(solver, rep):
    opts = get(rep, "options") or {}
    parts = []
    if solver != "gather":
        if solver == "paper" or get(rep, "solver") == "paper":
            ph = num(opts.get("photons"))
            if ph is not None:
                parts.append(f"{ph:.0e}".replace("e+0", "e").replace("e+", "e") + " photons")
        it = num(opts.get("iterations"))
        if it is not None:
            parts.append(f"<= {int(it)} it")
    ts = num(opts.get("texture_size"))
    if ts:
        parts.append(f"tex {int(ts)}")
    seed = num(opts.get("seed"))
    if seed:
        parts.append(f"seed {int(seed)}")
    return ", ".join(parts) if parts else "-"


def row_from(dataset, label, out: Path, wall_recover=None, status="ok"):
    solver, _ = parse_solver(label)
    ev = load_json(out / "evaluation.json")
    rep = load_json(out / "report.json")
    row = {"dataset": dataset, "solver": label, "status": status, "setup": setup_of(solver, rep)}
    (row["albedo_obs_mean"], row["albedo_obs_p95"], row["albedo_obs_max"]) = albedo_stats(ev, "observed")
    (row["albedo_fill_mean"], row["albedo_fill_p95"], row["albedo_fill_max"]) = albedo_stats(ev, "filled")
    row["shape_bias"], row["shape_bias_where"] = shape_bias(ev)
    row["shape_bias_abs"] = abs(row["shape_bias"]) if row["shape_bias"] is not None else None
    row["albedo_obs_texels"] = num(get(ev, "albedo", "observed", "texels"))
    row["albedo_fill_texels"] = num(get(ev, "albedo", "filled", "texels"))
    rr = get(ev, "rerender") or {}
    row["rerender_rel"] = num(rr.get("mean_rel_error"))
    row["rerender_noise"] = num(rr.get("noise_rel_error"))
    row["rerender_block"] = num(rr.get("block_rel_error"))
    row["rerender_block_noise"] = num(rr.get("block_noise_rel_error"))
    row["rerender_bias"] = num(rr.get("bias"))
    row["rerender_psnr"] = num(rr.get("psnr"))
    row["rerender_views"] = num(rr.get("views"))
    row.update(region_stats(ev))
    row["eval_seconds"] = num(get(ev, "seconds"))
    its = get(rep, "iterations")
    row["paper_max_rel_L"] = num(get(its, -1, "max_rel_L_error")) if isinstance(its, list) else None
    row["paper_mean_rel_L"] = num(get(its, -1, "mean_rel_L_error")) if isinstance(its, list) else None
    row["iterations"] = len(its) if isinstance(its, list) else None
    if isinstance(its, list):
        row["paper_max_rel_L_per_pass"] = [num(get(i, "max_rel_L_error")) for i in its]
    row["seconds"] = num(get(rep, "timings", "total"))
    if row["seconds"] is None:
        row["seconds"] = wall_recover
    row["rays"] = num(get(rep, "rays"))
    if ev is None and status == "ok":
        row["status"] = "no evaluation.json"
    if rep is None and row["status"] == "ok":
        row["status"] = "no report.json"
    return row


def cell(value, kind):
    if value is None:
        return "n/a"
    if kind == "s":
        return str(value)
    if kind == "pct":
        return f"{100 * value:.2f} %"
    if kind == "spct":
        return f"{100 * value:+.2f} %"
    if kind == "f1":
        return f"{value:.1f}"
    if kind == "f4":
        return f"{value:.4f}"
    if kind == "d":
        return f"{int(value)}"
    if kind == "g":
        return f"{value:.3g}"
    return str(value)


def table_text(rows):
    head = [h for _, h, _ in COLUMNS]
    body = [[cell(r.get(k), f) for k, _, f in COLUMNS] for r in rows]
    w = [max(len(x) for x in col) for col in zip(head, *body)]
    lines = ["  ".join(x.ljust(n) for x, n in zip(head, w)), "  ".join("-" * n for n in w)]
    lines += ["  ".join(x.ljust(n) for x, n in zip(b, w)) for b in body]
    return "\n".join(lines)


def table_md(rows):
    head = [h for _, h, _ in COLUMNS]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(cell(r.get(k), f) for k, _, f in COLUMNS) + " |" for r in rows]
    return "\n".join(lines)


def target_misses(rows):
    """One line per row: the issue's targets it misses, by how much."""
    out = []
    for r in rows:
        miss = []
        for key, limit, what in TARGETS:
            v = r.get(key)
            if v is None:
                miss.append(f"{what} n/a")
            elif v > limit:
                f = "f4" if key == "region_dxy" else "pct"
                miss.append(f"{what} {cell(v, f)} > {cell(limit, f)} ({v / limit:.1f}x)")
        out.append(f"- {r['dataset']} / {r['solver']}: " + ("; ".join(miss) if miss else "all met"))
    return out


def machine():
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    system = platform.platform()
    try:
        for line in Path("/etc/os-release").read_text().splitlines():
            if line.startswith("PRETTY_NAME="):
                system = line.split("=", 1)[1].strip().strip('"')
    except OSError:
        pass
    return {"host": platform.node(), "cpu": cpu, "cores": os.cpu_count(), "system": system}


def read_only_cmd(cmd):
    try:
        return subprocess.run(cmd, capture_output=True, text=True, timeout=30, cwd=ROOT).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None


def quick_views(src: Path, dst: Path):
    """A folder of links to every other view of src, at most QUICK_VIEWS."""
    views = sorted(p for p in src.iterdir() if p.suffix.lower() in (".exr", ".hdr", ".pfm"))
    pick = views[::2][:QUICK_VIEWS]
    if dst.exists():
        shutil.rmtree(dst)
    dst.mkdir(parents=True)
    for p in pick:
        (dst / p.name).symlink_to(p.resolve())
    return dst


def run(cmd, log_path: Path, dry):
    line = " ".join(shlex.quote(str(c)) for c in cmd)
    print("  $ " + line, flush=True)
    if dry:
        return 0, 0.0, ""
    t = time.time()
    with open(log_path, "w") as log:
        log.write(f"$ {line}\n")
        log.flush()
        try:
            rc = subprocess.run([str(c) for c in cmd], stdout=log, stderr=subprocess.STDOUT, cwd=ROOT).returncode
        except OSError as e:
            log.write(f"{e}\n")
            rc = 127
    tail = ""
    try:
        lines = [ln for ln in log_path.read_text(errors="replace").splitlines() if ln.strip()]
        tail = lines[-1][:160] if len(lines) > 1 else ""
    except OSError:
        pass
    return rc, time.time() - t, tail


def set_option(args, name, value):
    """args with `name value` set (replaced where present)."""
    args = list(args)
    if name in args:
        i = args.index(name)
        args[i + 1] = value
    else:
        args += [name, value]
    return args


def recover_settings(label, a):
    solver, photons = parse_solver(label)
    s = list((QUICK_SETTINGS if a.quick else FULL_SETTINGS)[solver])
    if solver != "gather":
        if photons:
            s = set_option(s, "--photons", photons)
        elif a.photons:
            s = set_option(s, "--photons", a.photons)
        if a.iterations:
            s = set_option(s, "--iterations", a.iterations)
    if a.seed is not None:
        s = set_option(s, "--seed", str(a.seed))
    if a.texture_size:
        s = set_option(s, "--texture-size", str(a.texture_size))
    return ["--solver", solver] + s + list(a.recover_arg)


def benchmark(a, datasets, solvers, out_root: Path):
    """Runs (or tabulates) every dataset x solver. Returns (rows, commands, failed, missing datasets)."""
    dsdir = Path(a.datasets_dir)
    rows, commands, failed, missing = [], [], False, []
    for name in datasets:
        ds = dsdir / name
        views = ds / "views"
        if not (ds / "scene.xml").exists() or not (ds / "truth.xml").exists() or not views.is_dir():
            print(f"{name}: no {ds}/scene.xml, truth.xml or views/ (run tools/datasets/make_datasets.py --render)")
            missing.append(name)
            for s in solvers:
                rows.append(row_from(name, s, out_root / name / s, status="no dataset"))
            failed = True
            continue
        if a.quick and not a.tabulate_only:
            views = out_root / name / "views-quick" if a.dry_run else quick_views(views, out_root / name / "views-quick")
        for label in solvers:
            out = out_root / name / label
            if a.tabulate_only:
                if out.is_dir():
                    rows.append(row_from(name, label, out))
                else:
                    print(f"{name} / {label}: no {out}, left out")
                continue
            print(f"{name} / {label}", flush=True)
            if not a.dry_run:
                out.mkdir(parents=True, exist_ok=True)
                for stale in ("evaluation.json", "report.json"):
                    (out / stale).unlink(missing_ok=True)
            cmd = [a.delight, "recover", ds / "scene.xml", "--images", views, "-o", out, "--force"]
            cmd += recover_settings(label, a)
            commands.append(" ".join(shlex.quote(str(c)) for c in cmd))
            rc, wall, tail = run(cmd, out_root / name / f"{label}.recover.log", a.dry_run)
            status = "ok"
            if rc != 0:
                status = f"recover rc {rc}: {tail}"
            else:
                cmd = [a.delight, "evaluate", out, "--truth", ds / "truth.xml", "--images", views]
                if a.seed is not None:
                    cmd += ["--seed", str(a.seed)]
                cmd += list(a.evaluate_arg)
                commands.append(" ".join(shlex.quote(str(c)) for c in cmd))
                rc2, _, tail2 = run(cmd, out_root / name / f"{label}.evaluate.log", a.dry_run)
                if rc2 != 0:
                    status = f"evaluate rc {rc2}: {tail2}"
            failed |= status != "ok"
            rows.append(row_from(name, label, out, wall_recover=wall, status=status))
    return rows, commands, failed, missing


def write_results(a, rows, commands, res: Path, extra_md=()):
    when = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    meta = {"date": when, "machine": machine(), "delight": read_only_cmd([a.delight, "--version"]),
            "commit": read_only_cmd(["git", "rev-parse", "--short", "HEAD"]), "quick": a.quick,
            "argv": sys.argv[1:], "commands": commands, "notes": a.note}
    res.parent.mkdir(parents=True, exist_ok=True)
    res.with_suffix(".json").write_text(json.dumps({"meta": meta, "columns": [k for k, _, _ in COLUMNS],
                                                    "rows": rows}, indent=1) + "\n")
    m = meta["machine"]
    md = [f"# Accuracy benchmark ({when})", "",
          f"Machine: {m['system']}, {m['cores']} cores, {m['cpu']}; delight {meta['delight'] or 'n/a'}, "
          f"commit {meta['commit'] or 'n/a'}{'; --quick' if a.quick else ''}.", "",
          "Albedo: relative error |rho - rho_true| / rho_true per texel and channel against the true "
          "reflectance (observed texels; hole-filled texels apart), no rescaling. Re-render: `delight "
          "evaluate`'s mean relative luminance error of the re-rendered views against the input views "
          "per pixel (with the share its own render noise alone would give) and over 8x8 pixel blocks, "
          "and the pooled bias. Region: worst |Y_rerendered / Y_original - 1| and worst |dx|, |dy| of "
          "chromaticity over the paper-style regions (per shape, the view where it covers most). "
          "Paper max rel L: the paper's own measure after the last pass (0 by construction for gather). "
          "Recover s: `delight recover` total; rays: all rays of recover. Written by `bench/accuracy/run.py`.",
          "", table_md(rows), "", "Targets of issue 4 missed:", ""] + target_misses(rows) + list(extra_md)
    if a.note:
        md += [""] + list(a.note)
    if commands:
        md += ["", "Commands:", "", "```"] + commands + ["```"]
    md.append("")
    res.with_suffix(".md").write_text("\n".join(md))
    print(f"\nwrote {res.with_suffix('.json')} and {res.with_suffix('.md')}")


def gate_config(path: Path):
    cfg = load_json(path) if path.exists() else None
    run_cfg = dict(GATE_RUN)
    if isinstance(cfg, dict) and isinstance(cfg.get("run"), dict):
        run_cfg.update(cfg["run"])
    return cfg, run_cfg


def apply_run_cfg(a, run_cfg):
    a.quick = bool(run_cfg.get("quick", True))
    a.recover_arg = list(run_cfg.get("recover_args", [])) + list(a.recover_arg)
    a.evaluate_arg = list(run_cfg.get("evaluate_args", [])) + list(a.evaluate_arg)
    return list(run_cfg["datasets"]), list(run_cfg["solvers"])


def do_gate(a):
    path = Path(a.gate)
    cfg, run_cfg = gate_config(path)
    if not isinstance(cfg, dict) or not isinstance(cfg.get("thresholds"), dict):
        print(f"{path}: no thresholds (write them with --calibrate)")
        return 2
    datasets, solvers = apply_run_cfg(a, run_cfg)
    missing = [d for d in datasets if not all((Path(a.datasets_dir) / d / f).exists()
                                              for f in ("scene.xml", "truth.xml", "views"))]
    if missing:
        print(f"skip: datasets missing: {', '.join(missing)} (tools/datasets/make_datasets.py --render)")
        return 77
    t0 = time.time()
    rows, commands, failed, _ = benchmark(a, datasets, solvers, Path(a.out))
    print()
    print(table_text(rows))
    bad = []
    print(f"\ngate ({path.name}): value <= threshold")
    for r in rows:
        key = f"{r['dataset']}/{r['solver']}"
        th = cfg["thresholds"].get(key)
        if not isinstance(th, dict):
            bad.append(f"{key}: no thresholds")
            continue
        for metric, t in th.items():
            limit = num(get(t, "threshold"))
            v = num(r.get(metric))
            ok = v is not None and limit is not None and v <= limit
            print(f"  {'ok  ' if ok else 'FAIL'} {key:22s} {metric:18s} {v if v is not None else 'n/a':>12.6}"
                  f" <= {limit:.6f}  (calibrated mean {num(get(t, 'mean')) or 0:.6f})")
            if not ok:
                bad.append(f"{key} {metric} = {v} > {limit}")
    if failed:
        bad += [f"{r['dataset']}/{r['solver']}: {r['status']}" for r in rows if r["status"] != "ok"]
    if a.results:
        write_results(a, rows, commands, Path(a.results))
    print(f"\n{'FAILED' if bad else 'passed'} in {time.time() - t0:.0f} s")
    for b in bad:
        print("  " + b)
    return 1 if bad else 0


def do_calibrate(a):
    path = Path(a.calibrate)
    _, run_cfg = gate_config(path)
    datasets, solvers = apply_run_cfg(a, run_cfg)
    per_seed, seconds = {}, []
    for seed in a.seeds:
        a.seed = seed
        t0 = time.time()
        rows, _, failed, missing = benchmark(a, datasets, solvers, Path(a.out) / f"seed-{seed}")
        seconds.append(round(time.time() - t0, 1))
        if failed or missing:
            print("a run failed; no thresholds written")
            return 1
        print(table_text(rows))
        for r in rows:
            per_seed.setdefault(f"{r['dataset']}/{r['solver']}", []).append(r)
    thresholds = {}
    for key, rs in per_seed.items():
        thresholds[key] = {}
        for metric in GATE_METRICS:
            vals = [num(r.get(metric)) for r in rs]
            if any(v is None for v in vals):
                continue
            mean = sum(vals) / len(vals)
            spread = max(vals) - min(vals)
            margin = max(GATE_SPREAD_FACTOR * spread, GATE_REL_MARGIN * mean)
            thresholds[key][metric] = {
                "measured": [round(v, 7) for v in vals], "mean": round(mean, 7), "spread": round(spread, 7),
                "margin_from": "spread" if GATE_SPREAD_FACTOR * spread > GATE_REL_MARGIN * mean else "relative",
                "threshold": round(mean + margin, 7)}
    m = machine()
    doc = {
        "about": "Thresholds of the CI accuracy gate (ctest accuracy.quick: bench/accuracy/run.py --gate this file). "
                 "Values are fractions (0.01 = 1 %); lower is better; the gate fails when a value exceeds its threshold. "
                 "The seed changes recover's and evaluate's sampling (the input views stay the same), so the spread is "
                 "the run-to-run variation a change of random sequences causes; metrics set by the views' own noise "
                 "vary little and take the relative margin. Recalibrate with the command below after an intended "
                 "accuracy change, and say why in the commit.",
        "date": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d"),
        "machine": f"{m['system']}, {m['cores']} cores, {m['cpu']}",
        "delight": read_only_cmd([a.delight, "--version"]),
        "commit": read_only_cmd(["git", "rev-parse", "--short", "HEAD"]),
        "command": "python3 bench/accuracy/run.py --delight build/delight --calibrate bench/accuracy/ci_thresholds.json --seeds "
                   + " ".join(str(s) for s in a.seeds),
        "seeds": a.seeds, "seconds_per_run": seconds, "gate_seed": 0,
        "rule": THRESHOLD_RULE, "run": run_cfg, "thresholds": thresholds}
    path.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"wrote {path}")
    return 0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--delight", default=str(ROOT / "build" / "delight"))
    ap.add_argument("--datasets-dir", default=str(ROOT / "datasets"))
    ap.add_argument("--dataset", action="append", help=f"default: {', '.join(DATASETS)}")
    ap.add_argument("--solver", action="append", help="gather, fixed-point, paper, or e.g. paper-1e8 (default: the three)")
    ap.add_argument("--photons", help="--photons for recover (iterative solvers)")
    ap.add_argument("--iterations", help="--iterations for recover (iterative solvers)")
    ap.add_argument("--seed", type=int, help="--seed for recover and evaluate")
    ap.add_argument("--texture-size", type=int, help="--texture-size for recover")
    ap.add_argument("--recover-arg", action="append", default=[], help="extra argument for recover (--recover-arg=--x)")
    ap.add_argument("--evaluate-arg", action="append", default=[], help="extra argument for evaluate")
    ap.add_argument("--quick", action="store_true", help="fewer views and photons (CI)")
    ap.add_argument("--out", help="output folder (default out/bench-accuracy; with --quick, --gate or --calibrate "
                    "out/bench-accuracy/quick)")
    ap.add_argument("--results", default=None, help="writes RESULTS.json and RESULTS.md (default bench/accuracy/latest; "
                    "with --quick OUT/results; with --gate none unless given)")
    ap.add_argument("--note", action="append", default=[], help="a line for RESULTS.md (repeatable)")
    ap.add_argument("--tabulate-only", action="store_true", help="run nothing; tabulate OUT")
    ap.add_argument("--dry-run", action="store_true", help="print the commands only")
    ap.add_argument("--gate", help="CI gate: run FILE's reduced benchmark, compare with FILE's thresholds")
    ap.add_argument("--calibrate", help="run the gate's benchmark once per --seeds, write FILE's thresholds")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    a = ap.parse_args(argv)
    for s in a.solver or []:
        try:
            parse_solver(s)
        except argparse.ArgumentTypeError as e:
            ap.error(str(e))

    if a.out is None:
        a.out = str(ROOT / "out" / "bench-accuracy" / ("quick" if a.quick or a.gate or a.calibrate else ""))
    if a.gate:
        return do_gate(a)
    if a.calibrate:
        return do_calibrate(a)
    datasets = a.dataset or DATASETS
    solvers = a.solver or SOLVERS
    rows, commands, failed, _ = benchmark(a, datasets, solvers, Path(a.out))
    if a.dry_run:
        return 0
    print()
    print(table_text(rows))
    write_results(a, rows, commands, Path(a.results or (Path(a.out) / "results" if a.quick else HERE / "latest")))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
