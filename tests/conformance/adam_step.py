#!/usr/bin/env python3
"""One Adam step of Mitsuba 3 (llvm_ad_rgb, prb) on one texture of a scene written by
`delight recover`: the recovered albedo as the starting point of differentiable rendering.

    adam_step.py OUT/scene.xml SHAPE_ID VIEW_ID REFERENCE.exr [--lr 1e-3] [--spp 16]

Loads OUT/scene.xml as it is, makes SHAPE_ID's reflectance bitmap (`<shape>.bsdf.reflectance.data`)
differentiable, renders VIEW_ID with the prb integrator, loss = mean squared error against
REFERENCE.exr, backward pass, one mi.ad.Adam step, clip to [0, 1]. Losses before and after are
evaluated with the same seeds (common random numbers), so their difference is the step's effect,
not render noise; the spread of the loss over those seeds is reported too. A second gradient at
0.8 × the recovered texture shows the gradient points back towards it. Prints one JSON object.

Runs in its own process: with an unusable libLLVM, Dr.Jit aborts the process (tools/mitsuba_env.py).
"""
import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tools"))
import mitsuba_env  # noqa: E402

EVAL_SEEDS = (100, 101, 102, 103)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scene")
    ap.add_argument("shape")
    ap.add_argument("view")
    ap.add_argument("reference")
    ap.add_argument("--lr", type=float, default=1e-3)
    ap.add_argument("--spp", type=int, default=16, help="samples per pixel of the gradient render")
    ap.add_argument("--eval-spp", type=int, default=32, help="samples per pixel of each loss evaluation")
    ap.add_argument("--max-depth", type=int, default=-1)
    a = ap.parse_args(argv)

    lib = mitsuba_env.configure()
    import numpy as np
    import mitsuba as mi
    mi.set_variant("llvm_ad_rgb")
    import drjit as dr

    t0 = time.time()
    scene = mi.load_file(a.scene)
    params = mi.traverse(scene)
    keys = [k for k in params.keys() if k.startswith(a.shape + ".") and k.endswith("reflectance.data")]
    if len(keys) != 1:
        raise SystemExit(f"adam_step: expected one reflectance bitmap on shape {a.shape}, found {keys}")
    key = keys[0]
    sensors = [s.id() for s in scene.sensors()]
    if a.view not in sensors:
        raise SystemExit(f"adam_step: no sensor {a.view} in {a.scene} ({sensors})")
    si = sensors.index(a.view)
    ref_np = np.array(mi.Bitmap(a.reference), dtype=np.float32)[:, :, :3]
    ref = mi.TensorXf(np.ascontiguousarray(ref_np))
    integrator = mi.load_dict({"type": "prb", "max_depth": a.max_depth})
    rho0 = mi.TensorXf(params[key])

    def loss(seed, spp):
        img = mi.render(scene, params, sensor=si, integrator=integrator, spp=spp, seed=seed)
        return dr.mean(dr.square(img - ref), axis=None)

    def value(x):
        return float(np.array(x).ravel()[0])

    def evaluate():
        with dr.suspend_grad():
            return [value(loss(s, a.eval_spp)) for s in EVAL_SEEDS]

    def gradient(opt):
        params.update(opt)
        lo = loss(1, a.spp)
        dr.backward(lo)
        return value(lo), np.array(dr.grad(opt[key]))

    opt = mi.ad.Adam(lr=a.lr)
    opt[key] = mi.TensorXf(rho0)
    params.update(opt)
    before = evaluate()
    grad_loss, g = gradient(opt)
    opt.step()
    opt[key] = dr.clip(opt[key], 0.0, 1.0)
    params.update(opt)
    after = evaluate()
    rho1 = np.array(params[key])

    # The gradient where the texture is 20 % too dark: it must ask for brighter texels.
    opt_dark = mi.ad.Adam(lr=a.lr)
    opt_dark[key] = mi.TensorXf(rho0) * 0.8
    _, g_dark = gradient(opt_dark)

    r0 = np.array(rho0)
    result = {
        "libllvm": lib, "variant": mi.variant(), "key": key, "texture_shape": list(r0.shape),
        "texture_dtype": str(r0.dtype), "lr": a.lr, "spp": a.spp, "eval_spp": a.eval_spp,
        "eval_seeds": list(EVAL_SEEDS), "loss_before": before, "loss_after": after,
        "loss_grad_render": grad_loss,
        "grad_finite": bool(np.isfinite(g).all()), "grad_nonzero_fraction": float(np.mean(g != 0)),
        "grad_mean": float(g.mean()), "grad_abs_mean": float(np.abs(g).mean()),
        "grad_dark_mean": float(g_dark.mean()), "grad_dark_finite": bool(np.isfinite(g_dark).all()),
        "texture_change_abs_mean": float(np.abs(rho1 - r0).mean()),
        "seconds": time.time() - t0,
    }
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
