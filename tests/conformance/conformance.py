"""Shared helpers for the conformance tests: delight's renders checked against Mitsuba 3.

Two numbers decide whether an image conforms to a reference:
  bias      = (mean(delight) - mean(ref)) / mean(ref), over all pixels and channels;
  outliers  = fraction of pixel-channels with |delight - ref| > 5 sigma, where
              sigma^2 = delight's variance of the pixel mean (its --variance output)
                      + the reference's variance of the mean, where known
                      + a noise floor (floor_abs^2 + (floor_rel * ref)^2) for references that carry
                        noise of their own we cannot model (stated per scene, with the reason).
With honest variances and an unbiased renderer, ~6e-5 % of pixel-channels exceed 5 sigma, so the
0.5 % target leaves room for heavy tails only; a systematic error of a few sigma fails it.

Environment: DELIGHT_BIN (default /work/main/build/delight), DELIGHT_WORK (default
/tmp/delight-conformance), DELIGHT_SHARED_DATA (default /work/shared/data; missing: exit 77).
Only the standard library, numpy and mitsuba are used.
"""
import json
import os
import subprocess
import sys
import time
import unittest
from pathlib import Path

import numpy as np

SKIP = 77  # CTest's SKIP_RETURN_CODE
BIAS_LIMIT = 0.005      # |bias| <= 0.5 %
OUTLIER_LIMIT = 0.005   # > 5 sigma fraction <= 0.5 %
SIGMAS = 5.0


def delight_bin() -> Path:
    return Path(os.environ.get("DELIGHT_BIN", "/work/main/build/delight"))


def work_dir(*parts) -> Path:
    p = Path(os.environ.get("DELIGHT_WORK", "/tmp/delight-conformance")).joinpath(*parts)
    p.mkdir(parents=True, exist_ok=True)
    return p


def shared_data() -> Path:
    return Path(os.environ.get("DELIGHT_SHARED_DATA", "/work/shared/data"))


def mitsuba_data() -> Path:
    return shared_data() / "mitsuba"


# --- Mitsuba -----------------------------------------------------------------------------------
_variant = None


def mitsuba(variant: str = None):
    """Imports mitsuba with a variant set once per process. scalar_rgb by default: with Debian 12's
    libLLVM 15 or 16, llvm_ad_rgb loads but aborts the process inside LLVM while compiling a render
    ("Cannot select: fminimum"), and it cannot be caught; libLLVM 19 works, and for llvm_* variants
    tools/mitsuba_env.py points DRJIT_LIBLLVM_PATH at it. DELIGHT_MITSUBA_VARIANT overrides."""
    global _variant
    want = variant or os.environ.get("DELIGHT_MITSUBA_VARIANT", "scalar_rgb")
    if want.startswith("llvm") and _variant is None:
        sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tools"))
        import mitsuba_env
        mitsuba_env.configure()
    import mitsuba as mi
    if _variant is None:
        mi.set_variant(want)
        _variant = want
    return mi


def read_exr(path) -> np.ndarray:
    """An image file as float32 (H, W, C), C = 3 for RGB files (alpha and extra channels dropped
    when the file has more than the colour channels)."""
    mi = mitsuba()
    bmp = mi.Bitmap(str(path))
    if bmp.pixel_format() in (mi.Bitmap.PixelFormat.RGBA, mi.Bitmap.PixelFormat.RGB,
                              mi.Bitmap.PixelFormat.Y, mi.Bitmap.PixelFormat.YA):
        bmp = bmp.convert(component_format=mi.Struct.Type.Float32)
    a = np.array(bmp, dtype=np.float32, copy=True)
    if a.ndim == 2:
        a = a[:, :, None]
    if a.shape[2] in (4, 2):  # colour + alpha
        a = a[:, :, :-1]
    elif a.shape[2] > 4:      # multichannel (moment, aov …): the first three are the image
        a = a[:, :, :3]
    return a


def write_exr(path, img: np.ndarray):
    mi = mitsuba()
    mi.Bitmap(np.ascontiguousarray(img, dtype=np.float32)).write(str(path))


def mitsuba_render(scene_path, spp: int, seeds: int = 16, seed0: int = 1000, sensor: int = 0,
                   params: dict = None):
    """Renders with Mitsuba as `seeds` independent renders of spp/seeds samples each and returns
    (mean image, variance of the mean, seconds). The variance comes from the spread of the seeds
    (the `moment` integrator would give it in one render, but it writes its moments in XYZ, whose
    second moments cannot be brought back to per-channel RGB). params override <default>s."""
    mi = mitsuba()
    per = max(1, spp // seeds)
    t = time.time()
    scene = mi.load_file(str(scene_path), **(params or {}))
    imgs = np.stack([np.array(mi.render(scene, sensor=sensor, spp=per, seed=seed0 + s),
                              dtype=np.float64)[:, :, :3] for s in range(seeds)])
    mean = imgs.mean(0)
    var = imgs.var(0, ddof=1) / seeds
    return mean.astype(np.float32), var.astype(np.float32), time.time() - t


def mitsuba_sample_variance(scene_path, name: str, spp: int = 512, seeds: int = 16,
                            params: dict = None) -> np.ndarray:
    """Mitsuba's per-sample variance of each pixel (variance of the mean x spp), from `seeds`
    renders; cached in $DELIGHT_WORK/mitsuba_cache/<name>_sample_variance.exr. It gives the noise
    of a Mitsuba reference of known sample count: delight's own variance cannot, since its
    estimator may be less noisy than Mitsuba's (constant emitters, delta lights)."""
    mi = mitsuba()
    cache = work_dir("mitsuba_cache") / f"{name}_{mi.__version__}_{spp}_{seeds}_sample_variance.exr"
    if cache.exists():
        return read_exr(cache)
    _, var, _ = mitsuba_render(scene_path, spp=spp, seeds=seeds, params=params)
    ps = (var.astype(np.float64) * (max(1, spp // seeds) * seeds)).astype(np.float32)
    write_exr(cache, ps)
    return ps


# --- delight -----------------------------------------------------------------------------------
class DelightError(RuntimeError):
    pass


def run_delight(scene, out, spp=None, max_depth=None, seed=None, sensor=None, defines=None,
                threads=None, variance=True, timeout=1200):
    """Runs `delight render` and returns the seconds it took. Raises DelightError with delight's
    message when it exits non-zero."""
    cmd = [str(delight_bin()), "render", str(scene)]
    if sensor is not None:
        cmd += ["--sensor", str(sensor)]
    if spp is not None:
        cmd += ["--spp", str(spp)]
    if max_depth is not None:
        cmd += ["--max-depth", str(max_depth)]
    if seed is not None:
        cmd += ["--seed", str(seed)]
    for k, v in (defines or {}).items():
        cmd += ["-D", f"{k}={v}"]
    if threads is not None:
        cmd += ["--threads", str(threads)]
    if variance:
        cmd += ["--variance"]
    cmd += ["-o", str(out)]
    t = time.time()
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    dt = time.time() - t
    if proc.returncode != 0:
        raise DelightError(f"{' '.join(cmd)}\n  exit {proc.returncode}: "
                           f"{(proc.stderr or proc.stdout).strip()}")
    return dt


def render_delight(scene, name, spp, **kw):
    """Renders one sensor to $DELIGHT_WORK/<name>.exr; returns (image, variance of mean, seconds)."""
    out = work_dir() / f"{name}.exr"
    for p in (out, out.with_name(f"{name}_variance.exr")):
        if p.exists():
            p.unlink()
    dt = run_delight(scene, out, spp=spp, variance=True, **kw)
    img = read_exr(out)
    var = read_exr(out.with_name(f"{name}_variance.exr"))
    return img, var, dt


def mitsuba_views(scene_path, views, names):
    """Renders every sensor of the scene with Mitsuba (its own spp, seed = the sensor's index) to
    VIEWS/<names[k]>.exr, the images recover reads."""
    mi = mitsuba()
    Path(views).mkdir(parents=True, exist_ok=True)
    scene = mi.load_file(str(scene_path))
    for k, s in enumerate(scene.sensors()):
        mi.util.write_bitmap(str(Path(views) / f"{names[k]}.exr"), mi.render(scene, sensor=s, seed=k), write_async=False)


def recover_albedo_bias(scene, views, out, extra=()):
    """`delight recover SCENE --images VIEWS -o OUT` (+ extra arguments), then `evaluate --truth
    SCENE`; returns {shape: ratio bias of its observed texels' albedo}. Raises DelightError."""
    for cmd in ([str(delight_bin()), "recover", str(scene), "--images", str(views), "-o", str(out), "--force", "-q", *extra],
                [str(delight_bin()), "evaluate", str(out), "--truth", str(scene), "--no-render", "-q"]):
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=1200)
        if proc.returncode != 0:
            raise DelightError(f"{' '.join(cmd)}: exit {proc.returncode}: {proc.stderr.strip()}")
    ev = json.loads((Path(out) / "evaluation.json").read_text())
    return {s: v["albedo"]["observed"]["ratio_bias"] for s, v in ev["shapes"].items()}


# --- metrics -----------------------------------------------------------------------------------
def bias(img: np.ndarray, ref: np.ndarray) -> float:
    """Relative difference of the means over all pixels and channels."""
    m = float(np.mean(ref, dtype=np.float64))
    return (float(np.mean(img, dtype=np.float64)) - m) / m


def outlier_fraction(img, ref, var, var_ref=None, floor_abs=0.0, floor_rel=0.0,
                     sigmas=SIGMAS) -> float:
    """Fraction of pixel-channels with |img - ref| > sigmas * sigma (see the module comment)."""
    img = np.asarray(img, np.float64)
    ref = np.asarray(ref, np.float64)
    s2 = np.asarray(var, np.float64).copy()
    if var_ref is not None:
        s2 += np.asarray(var_ref, np.float64)
    s2 += floor_abs ** 2 + (floor_rel * ref) ** 2
    d = np.abs(img - ref)
    # A zero sigma admits only an exact match (up to float32 rounding of the files).
    bad = d > sigmas * np.sqrt(s2) + 1e-6 * np.abs(ref)
    bad |= ~np.isfinite(img)
    return float(np.mean(bad))


def compare(img, ref, var=None, var_ref=None, floor_abs=0.0, floor_rel=0.0):
    """The metrics as a dict; the outlier fraction is None without a variance."""
    if img.shape != ref.shape:
        raise ValueError(f"image shapes differ: {img.shape} vs {ref.shape}")
    r = {"bias": bias(img, ref),
         "rmse": float(np.sqrt(np.mean((np.asarray(img, np.float64) - ref) ** 2))),
         "mean": float(np.mean(img, dtype=np.float64)),
         "ref_mean": float(np.mean(ref, dtype=np.float64)),
         "outliers": None}
    if var is not None:
        r["outliers"] = outlier_fraction(img, ref, var, var_ref, floor_abs, floor_rel)
        # ~0.27 % for Gaussian noise with honest variances: a second check on the sigmas
        r["outliers_3sigma"] = outlier_fraction(img, ref, var, var_ref, floor_abs, floor_rel, 3.0)
    return r


# --- reporting ---------------------------------------------------------------------------------
_HEADER = False


def record(scene: str, spp: int, metrics: dict, seconds: float, **extra) -> dict:
    """Prints one table row and appends it as one JSON line to $DELIGHT_WORK/conformance.json."""
    global _HEADER
    row = {"scene": scene, "spp": spp, "bias_pct": 100 * metrics["bias"],
           "outliers_5sigma_pct": None if metrics["outliers"] is None else 100 * metrics["outliers"],
           "outliers_3sigma_pct": None if metrics.get("outliers_3sigma") is None
           else 100 * metrics["outliers_3sigma"],
           "seconds": seconds, "time": time.strftime("%Y-%m-%dT%H:%M:%S")}
    row.update(extra)
    row["passed"] = (abs(metrics["bias"]) <= BIAS_LIMIT and metrics["outliers"] is not None
                     and metrics["outliers"] <= OUTLIER_LIMIT)
    if not _HEADER:
        print(f"\n{'scene':44s} {'spp':>6s} {'bias %':>8s} {'>5σ %':>7s} {'>3σ %':>7s} "
              f"{'time s':>7s}  result", flush=True)
        _HEADER = True
    o5 = row["outliers_5sigma_pct"]
    o3 = row["outliers_3sigma_pct"]
    print(f"{scene:44s} {spp:6d} {row['bias_pct']:+8.3f} "
          f"{'-' if o5 is None else f'{o5:7.3f}':>7s} {'-' if o3 is None else f'{o3:7.3f}':>7s} "
          f"{seconds:7.1f}  {'ok' if row['passed'] else 'FAIL'}", flush=True)
    with open(work_dir() / "conformance.json", "a") as f:
        f.write(json.dumps(row) + "\n")
    return row


class ConformanceCase(unittest.TestCase):
    def check_row(self, row: dict):
        self.assertLessEqual(abs(row["bias_pct"]), 100 * BIAS_LIMIT,
                             f"{row['scene']}: bias {row['bias_pct']:+.3f} %")
        self.assertLessEqual(row["outliers_5sigma_pct"], 100 * OUTLIER_LIMIT,
                             f"{row['scene']}: {row['outliers_5sigma_pct']:.3f} % beyond 5 sigma")


def main():
    """unittest entry point: 77 when the shared data or delight is missing, 0 only on success."""
    if not mitsuba_data().is_dir():
        print(f"skipped: shared data not found at {mitsuba_data()} (set DELIGHT_SHARED_DATA)")
        sys.exit(SKIP)
    if not delight_bin().exists():
        print(f"skipped: delight not found at {delight_bin()} (set DELIGHT_BIN)")
        sys.exit(SKIP)
    result = unittest.main(exit=False, verbosity=2).result
    sys.exit(0 if result.wasSuccessful() else 1)
