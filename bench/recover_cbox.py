#!/usr/bin/env python3
"""End-to-end `delight recover` on datasets/cbox with 8 views (256², automatic texture sizes, the
default solver): wall time, CPU time, peak memory (max RSS), the stage timings of report.json and
the albedo error of `delight evaluate --no-render`. Target (issue 7): <= 15 s on a 2-core machine.

    python3 bench/recover_cbox.py [--delight build/delight] [--out out/bench-recover] [--repeat N] [-- extra recover args]
"""
import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
VIEWS = ["view_front", "view_top", "view_front_left", "view_front_right", "view_back_left", "view_back_right", "view_up",
         "view_low_back"]


def cpu_model():
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--delight", default=str(ROOT / "build" / "delight"))
    ap.add_argument("--out", default=str(ROOT / "out" / "bench-recover"))
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("extra", nargs="*")
    a = ap.parse_args()
    data = ROOT / "datasets" / "cbox"
    out = Path(a.out)
    (out / "none").mkdir(parents=True, exist_ok=True)
    cmd = [a.delight, "recover", str(data / "scene.xml"), "--images", str(out / "none"), "-o", str(out / "recovered"),
           "--force", "-q"]
    for v in VIEWS:
        cmd += ["--image", f"{v}={data / 'views' / (v + '.exr')}"]
    cmd += a.extra
    print("command:", " ".join(cmd))
    print(f"machine: {cpu_model()}, {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} at start")
    runs = []
    for r in range(a.repeat):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        p = subprocess.run(cmd)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        if p.returncode != 0:
            print(f"recover failed with exit code {p.returncode}")
            return 1
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        rep = json.loads((out / "recovered" / "report.json").read_text())
        runs.append({"wall_s": wall, "cpu_s": cpu, "max_rss_mb": after.ru_maxrss / 1024.0, "timings": rep["timings"],
                     "rays": rep["rays"]})
        print(f"run {r + 1}: wall {wall:.1f} s, cpu {cpu:.1f} s, peak memory {after.ru_maxrss / 1024.0:.0f} MB, "
              f"rays {rep['rays']:.3g}; stages " + ", ".join(f"{k} {v:.2f}" for k, v in rep["timings"].items()))
    ev = subprocess.run([a.delight, "evaluate", str(out / "recovered"), "--truth", str(data / "truth.xml"), "--no-render", "-q"],
                        capture_output=True, text=True)
    err = None
    if ev.returncode == 0:
        e = json.loads((out / "recovered" / "evaluation.json").read_text())
        err = e["albedo"]["observed"]
        print(f"albedo error (observed texels): mean {100 * err['mean']:.2f} %, p95 {100 * err['p95']:.2f} %")
    best = min(runs, key=lambda r: r["wall_s"])
    result = {"date": time.strftime("%Y-%m-%d"), "machine": cpu_model(), "cores": os.cpu_count(), "command": cmd,
              "runs": runs, "best_wall_s": best["wall_s"], "target_s": 15.0, "albedo_observed": err}
    (ROOT / "bench" / "recover_cbox_latest.json").write_text(json.dumps(result, indent=1) + "\n")
    print(f"best wall {best['wall_s']:.1f} s against the 15 s target: {'met' if best['wall_s'] <= 15 else 'missed'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
