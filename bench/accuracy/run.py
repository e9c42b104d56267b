#!/usr/bin/env python3
"""Accuracy benchmark: every dataset x solver, `delight recover` then `delight evaluate`, one table.

    python3 bench/accuracy/run.py [--delight build/delight] [--dataset NAME]... [--solver S]...
                                  [--photons N] [--quick] [--out out/bench-accuracy]
                                  [--tabulate-only] [--dry-run] [--recover-arg ARG]...

For every dataset datasets/<name>/ (truth.xml, scene.xml, views/) and solver S (gather,
fixed-point, paper) it runs

    delight recover datasets/<name>/scene.xml --images VIEWS -o OUT/<name>/<S> --solver S --force [--photons N]
    delight evaluate OUT/<name>/<S> --truth datasets/<name>/truth.xml --images VIEWS

reads OUT/<name>/<S>/evaluation.json and OUT/<name>/<S>/report.json, prints one table and writes
it to bench/accuracy/latest.json and bench/accuracy/latest.md (with the date, the machine, the
delight version and the git commit). Standard library only.

--quick (for CI): every other view of each dataset, at most QUICK_VIEWS (VIEWS is then a folder of
links under OUT/<name>/views-quick/; delight must accept a folder that lacks some sensors' images),
--photons 1e6 unless given, --iterations 3 for the iterative solvers.
--tabulate-only: run nothing, tabulate what OUT already holds. Exit status 1 when a run failed
(the table is written anyway, "n/a" where a number is missing).

EXPECTED JSON LAYOUTS (every field optional; a missing one prints "n/a")
=========================================================================
OUT/report.json (written by `delight recover`; as src/pipeline/recover.cpp writes it now):
    {
      "solver": "gather" | "fixed-point" | "paper",
      "iterations": [                                   # one entry per solver pass, in order
        {"iteration": 0, "mean_rel_L_error": float, "max_rel_L_error": float,
         "rho_change": float, "seconds": float, "rays": int}, ...],
      "rays": int,                                      # all rays, direct lighting included
      "direct_rays": int,
      "timings": {"load": s, "bvh": s, "atlas": s, "bake": s, "direct": s, "solve": s,
                  "write": s, "total": s},
      "shapes": {"<id>": {"texture_size": int, "texels": int, "observed": int, "holes": int}}
    }
  Read here: iterations[-1].max_rel_L_error (the paper's error), len(iterations), timings.total
  (else the measured wall time of `recover`), rays.

OUT/evaluation.json (written by `delight evaluate`; assumed, the command does not exist yet):
    {
      "albedo": {                                       # over all shapes (optional, see below)
        "observed": {"mean": float, "p95": float, "max": float, "texels": int},
        "filled":   {"mean": float, "p95": float, "max": float, "texels": int}},
      "shapes": {"<id>": {"albedo": {"observed": {...as above...}, "filled": {...}}}},
      "rerender": {"mean_rel_error": float, "psnr": float},    # over all views (optional)
      "views": {"<sensor id>": {"mean_rel_error": float, "psnr": float}}
    }
  Albedo errors are relative (|rho_recovered - rho_true| / rho_true, per texel), "observed" over
  the texels some camera saw, "filled" over the hole-filled texels. Without the "albedo" summary
  the table aggregates "shapes": mean = texel-weighted mean of the shapes' means (equal weights
  without "texels"), p95 = the largest shape p95 (an upper bound), max = the largest max.
  Without "rerender": mean over "views" of mean_rel_error and of psnr.
"""
import argparse
import datetime as _dt
import json
import math
import os
import platform
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
DATASETS = ["cbox", "cbox-blue-ceiling", "cbox-picture", "cbox-colour-light", "room-lights"]
SOLVERS = ["gather", "fixed-point", "paper"]
QUICK_VIEWS = 6
QUICK_PHOTONS = "1e6"
QUICK_ITERATIONS = "3"

COLUMNS = [  # key, header, format
    ("dataset", "dataset", "s"), ("solver", "solver", "s"),
    ("albedo_obs_mean", "albedo obs mean", "pct"), ("albedo_obs_p95", "obs p95", "pct"),
    ("albedo_obs_max", "obs max", "pct"),
    ("albedo_fill_mean", "filled mean", "pct"), ("albedo_fill_p95", "filled p95", "pct"),
    ("albedo_fill_max", "filled max", "pct"),
    ("rerender_rel", "re-render rel", "pct"), ("rerender_psnr", "PSNR dB", "f1"),
    ("paper_max_rel_L", "paper max rel L", "pct"), ("iterations", "iter", "d"),
    ("seconds", "time s", "f1"), ("rays", "rays", "g"), ("status", "status", "s"),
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


def rerender_stats(ev):
    r = get(ev, "rerender")
    if isinstance(r, dict):
        return num(r.get("mean_rel_error")), num(r.get("psnr"))
    views = get(ev, "views")
    if not isinstance(views, dict) or not views:
        return None, None
    rel = [num(get(v, "mean_rel_error")) for v in views.values()]
    psnr = [num(get(v, "psnr")) for v in views.values()]
    rel, psnr = [x for x in rel if x is not None], [x for x in psnr if x is not None]
    return (sum(rel) / len(rel) if rel else None), (sum(psnr) / len(psnr) if psnr else None)


def row_from(dataset, solver, out: Path, wall_recover=None, status="ok"):
    ev = load_json(out / "evaluation.json")
    rep = load_json(out / "report.json")
    row = {"dataset": dataset, "solver": solver, "status": status}
    (row["albedo_obs_mean"], row["albedo_obs_p95"], row["albedo_obs_max"]) = albedo_stats(ev, "observed")
    (row["albedo_fill_mean"], row["albedo_fill_p95"], row["albedo_fill_max"]) = albedo_stats(ev, "filled")
    row["rerender_rel"], row["rerender_psnr"] = rerender_stats(ev)
    its = get(rep, "iterations")
    row["paper_max_rel_L"] = num(get(its, -1, "max_rel_L_error")) if isinstance(its, list) else None
    row["iterations"] = len(its) if isinstance(its, list) else None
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
    if kind == "f1":
        return f"{value:.1f}"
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


def machine():
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"host": platform.node(), "cpu": cpu, "cores": os.cpu_count(), "system": platform.platform()}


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
    print("  $ " + " ".join(str(c) for c in cmd), flush=True)
    if dry:
        return 0, 0.0, ""
    t = time.time()
    with open(log_path, "w") as log:
        try:
            rc = subprocess.run([str(c) for c in cmd], stdout=log, stderr=subprocess.STDOUT, cwd=ROOT).returncode
        except OSError as e:
            log.write(f"{e}\n")
            rc = 127
    tail = ""
    try:
        lines = [ln for ln in log_path.read_text(errors="replace").splitlines() if ln.strip()]
        tail = lines[-1][:160] if lines else ""
    except OSError:
        pass
    return rc, time.time() - t, tail


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--delight", default=str(ROOT / "build" / "delight"))
    ap.add_argument("--datasets-dir", default=str(ROOT / "datasets"))
    ap.add_argument("--dataset", action="append", help=f"default: {', '.join(DATASETS)}")
    ap.add_argument("--solver", action="append", choices=SOLVERS, help="default: all three")
    ap.add_argument("--photons", help="--photons for recover (light paths per pass)")
    ap.add_argument("--recover-arg", action="append", default=[], help="extra argument for recover")
    ap.add_argument("--quick", action="store_true", help="fewer views and photons (CI)")
    ap.add_argument("--out", default=str(ROOT / "out" / "bench-accuracy"))
    ap.add_argument("--results", default=str(HERE / "latest"), help="writes RESULTS.json and RESULTS.md")
    ap.add_argument("--tabulate-only", action="store_true", help="run nothing; tabulate OUT")
    ap.add_argument("--dry-run", action="store_true", help="print the commands only")
    args = ap.parse_args(argv)

    dsdir, out_root = Path(args.datasets_dir), Path(args.out)
    datasets = args.dataset or DATASETS
    solvers = args.solver or SOLVERS
    photons = args.photons or (QUICK_PHOTONS if args.quick else None)
    rows, failed = [], False
    for name in datasets:
        ds = dsdir / name
        views = ds / "views"
        if not (ds / "scene.xml").exists() or not views.is_dir():
            print(f"{name}: no {ds}/scene.xml or views/ (run tools/datasets/make_datasets.py --render)")
            for s in solvers:
                rows.append(row_from(name, s, out_root / name / s, status="no dataset"))
            failed = True
            continue
        if args.quick and not args.tabulate_only and not args.dry_run:
            views = quick_views(views, out_root / name / "views-quick")
        for solver in solvers:
            out = out_root / name / solver
            print(f"{name} / {solver}", flush=True)
            if args.tabulate_only:
                rows.append(row_from(name, solver, out))
                continue
            out.mkdir(parents=True, exist_ok=True)
            for stale in ("evaluation.json", "report.json"):
                (out / stale).unlink(missing_ok=True)
            cmd = [args.delight, "recover", ds / "scene.xml", "--images", views, "-o", out, "--solver", solver, "--force"]
            if photons:
                cmd += ["--photons", photons]
            if args.quick and solver != "gather":
                cmd += ["--iterations", QUICK_ITERATIONS]
            cmd += args.recover_arg
            rc, wall, tail = run(cmd, out_root / name / f"{solver}.recover.log", args.dry_run)
            status = "ok"
            if rc != 0:
                status = f"recover rc {rc}: {tail}"
            else:
                cmd = [args.delight, "evaluate", out, "--truth", ds / "truth.xml", "--images", views]
                rc2, _, tail2 = run(cmd, out_root / name / f"{solver}.evaluate.log", args.dry_run)
                if rc2 != 0:
                    status = f"evaluate rc {rc2}: {tail2}"
            failed |= status != "ok"
            rows.append(row_from(name, solver, out, wall_recover=wall, status=status))
    if args.dry_run:
        return 0

    when = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    meta = {"date": when, "machine": machine(), "delight": read_only_cmd([args.delight, "--version"]),
            "commit": read_only_cmd(["git", "rev-parse", "--short", "HEAD"]), "quick": args.quick,
            "photons": photons, "recover_args": args.recover_arg}
    print()
    print(table_text(rows))
    res = Path(args.results)
    res.parent.mkdir(parents=True, exist_ok=True)
    res.with_suffix(".json").write_text(json.dumps({"meta": meta, "columns": [k for k, _, _ in COLUMNS],
                                                    "rows": rows}, indent=1) + "\n")
    m = meta["machine"]
    md = [f"# Accuracy benchmark ({when})", "",
          f"Machine: {m['host']}, {m['cpu']}, {m['cores']} cores; delight {meta['delight'] or 'n/a'}, "
          f"commit {meta['commit'] or 'n/a'}{'; --quick' if args.quick else ''}"
          f"{'; photons ' + photons if photons else ''}.", "",
          "Albedo errors are relative to the true albedo (observed texels, and hole-filled texels apart); "
          "re-render: `delight evaluate`'s mean relative error and PSNR against the input views; "
          "paper max rel L: the paper's error after the last pass (report.json). "
          "Written by `bench/accuracy/run.py`.", "", table_md(rows), ""]
    res.with_suffix(".md").write_text("\n".join(md))
    print(f"\nwrote {res.with_suffix('.json')} and {res.with_suffix('.md')}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
