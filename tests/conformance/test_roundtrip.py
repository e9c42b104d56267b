"""The Mitsuba 3 round trip (issue 6): Mitsuba renders a small scene, `delight recover` turns the
views into albedo textures and OUT/scene.xml, Mitsuba loads OUT/scene.xml as it is and renders every
view again; each re-render must match its input within 1 % plus the render noise. Then one Adam
step of Mitsuba's differentiable renderer (llvm_ad_rgb, prb) on one recovered texture
(adam_step.py), to show the output is a starting point for differentiable rendering.

The scene: a Cornell-like box open at the front (as the Cornell box; nothing behind the cameras is
left unseen), white floor and ceiling, red and green side walls, a back wall with a checker texture,
an area light under the ceiling; three 64² views. Mitsuba scalar_rgb, path tracer with unlimited
depth, box filter.

Per view, over the channel mean of every pixel (I0 = the input, seed 0; I1 = the same view with
seed 1, only to measure noise; R = the mean of two re-renders, seeds 2 and 3; DELIGHT_ROUNDTRIP_SEED=k
adds 10 k to them):
  mean error  |mean R - mean I0| / mean I0  <=  1 % + 3 sigma, sigma^2 = the variance of the two
              view means, each from its pair of seeds (sum over pixels of (a - b)^2 / 2, / pixels^2;
              halved for R, the mean of two);
  pixel error mean |R - I0| / mean I0  <=  1 % + what noise alone gives: for Gaussian noise
              E|R - I0| = sqrt(2/pi) sqrt(var R + var I0), measured as
              sqrt(L1(R2 - R3)^2 / 4 + L1(I0 - I1)^2 / 2) / mean I0, L1 = mean absolute value;
              5 % of that is allowed for the estimate's own spread.
Numbers go to $DELIGHT_WORK/roundtrip/roundtrip.json and the log.

Exit 77 when mitsuba cannot be imported or delight is missing. The Adam step alone is skipped,
with the reason, when llvm_ad_rgb does not work here (tools/mitsuba_env.py --check).
"""
import json
import os
import subprocess
import sys
import time
import unittest
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parents[1] / "tools"))
import conformance as C  # noqa: E402

RES = 64
SPP = 128            # inputs and re-renders alike
MEAN_LIMIT = 0.01    # "within 1 % plus the render noise"
PIXEL_LIMIT = 0.01
RECOVER = ["--texture-size", "64", "--gather-samples", "256", "--direct-samples", "512", "-q"]
TEXTURED = "back"    # the wall with a bitmap texture in the truth; its recovered texture gets the Adam step
SOLVED = ["floor", "ceiling", "back", "left", "right"]
VIEWS = ["front", "left_view", "right_view"]
# Seeds: input, its noise twin, the two re-renders. DELIGHT_ROUNDTRIP_SEED shifts them all (to see
# how the numbers move with the noise).
SEED_BASE = 10 * int(os.environ.get("DELIGHT_ROUNDTRIP_SEED", "0"))
SEEDS = {k: SEED_BASE + v for k, v in {"input": 0, "noise": 1, "render_a": 2, "render_b": 3}.items()}


def rectangle(id_, transform, bsdf, extra=""):
    return (f'<shape type="rectangle" id="{id_}"><transform name="to_world">{transform}</transform>'
            f"{bsdf}{extra}</shape>")


def diffuse(rgb):
    return f'<bsdf type="diffuse"><rgb name="reflectance" value="{rgb}"/></bsdf>'


def sensor(id_, origin, target):
    return (f'<sensor type="perspective" id="{id_}"><float name="fov" value="50"/>'
            f'<transform name="to_world"><lookat origin="{origin}" target="{target}" up="0, 1, 0"/></transform>'
            f'<sampler type="independent"><integer name="sample_count" value="{SPP}"/></sampler>'
            f'<film type="hdrfilm"><integer name="width" value="{RES}"/><integer name="height" value="{RES}"/>'
            f'<rfilter type="box"/></film></sensor>')


def scene_xml() -> str:
    # The box is [-1, 1]^3 without its front (z = +1); every wall faces inwards.
    return "\n".join([
        '<scene version="3.0.0">',
        '<integrator type="path"><integer name="max_depth" value="-1"/></integrator>',
        rectangle("floor", '<rotate x="1" angle="-90"/><translate y="-1"/>', diffuse("0.7, 0.7, 0.7")),
        rectangle("ceiling", '<rotate x="1" angle="90"/><translate y="1"/>', diffuse("0.7, 0.7, 0.7")),
        rectangle("back", '<translate z="-1"/>',
                  '<bsdf type="diffuse"><texture type="bitmap" name="reflectance">'
                  '<string name="filename" value="checker.exr"/><boolean name="raw" value="true"/>'
                  "</texture></bsdf>"),
        rectangle("left", '<rotate y="1" angle="90"/><translate x="-1"/>', diffuse("0.6, 0.1, 0.08")),
        rectangle("right", '<rotate y="1" angle="-90"/><translate x="1"/>', diffuse("0.12, 0.5, 0.1")),
        rectangle("light", '<scale value="0.3"/><rotate x="1" angle="90"/><translate y="0.98"/>',
                  diffuse("0"), '<emitter type="area"><rgb name="radiance" value="12, 11, 9"/></emitter>'),
        sensor("front", "0, 0, 3.2", "0, 0, 0"),
        sensor("left_view", "-0.7, 0.4, 3.0", "0, -0.1, -0.5"),
        sensor("right_view", "0.7, -0.4, 3.0", "0, 0.1, -0.5"),
        "</scene>", ""])


def checker() -> np.ndarray:
    y, x = np.mgrid[0:64, 0:64]
    on = (((x // 16) + (y // 16)) % 2 == 1)[:, :, None]
    return np.where(on, np.array([0.8, 0.7, 0.3]), np.array([0.25, 0.45, 0.7])).astype(np.float32)


def channel_mean(img: np.ndarray) -> np.ndarray:
    return np.asarray(img, np.float64)[:, :, :3].mean(axis=2)


def view_metrics(i0, i1, r2, r3) -> dict:
    """The two measures of the module comment, on channel-mean images."""
    r = (r2 + r3) / 2
    m = i0.mean()
    n = i0.size
    var_i = ((i0 - i1) ** 2 / 2).sum() / n ** 2
    var_r = ((r2 - r3) ** 2 / 2).sum() / n ** 2 / 2
    sigma = float(np.sqrt(var_i + var_r) / m)
    l1 = lambda d: float(np.abs(d).mean())
    pixel_noise = float(np.sqrt(l1(r2 - r3) ** 2 / 4 + l1(i0 - i1) ** 2 / 2) / m)
    return {"input_mean": float(m), "rerender_mean": float(r.mean()),
            "mean_rel_error": float(abs(r.mean() - m) / m), "mean_rel_bias": float((r.mean() - m) / m),
            "mean_sigma": sigma, "mean_limit": MEAN_LIMIT + 3 * sigma,
            "pixel_rel_error": l1(r - i0) / m, "pixel_noise": pixel_noise,
            "pixel_limit": PIXEL_LIMIT + 1.05 * pixel_noise,
            "input_pair_mean_diff": float((i0.mean() - i1.mean()) / m)}


class RoundTrip(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        t = time.time()
        cls.mi = mi = C.mitsuba("scalar_rgb")
        cls.dir = C.work_dir("roundtrip")
        cls.scene = cls.dir / "scene.xml"
        C.write_exr(cls.dir / "checker.exr", checker())
        cls.scene.write_text(scene_xml())
        views = cls.dir / "views"
        views.mkdir(exist_ok=True)
        truth = mi.load_file(str(cls.scene))
        names = [s.id() for s in truth.sensors()]
        assert names == VIEWS, names
        cls.inputs, cls.noise_inputs = {}, {}
        for k, name in enumerate(names):
            i0 = np.array(mi.render(truth, sensor=k, spp=SPP, seed=SEEDS["input"]), dtype=np.float32)[:, :, :3]
            i1 = np.array(mi.render(truth, sensor=k, spp=SPP, seed=SEEDS["noise"]), dtype=np.float32)[:, :, :3]
            C.write_exr(views / f"{name}.exr", i0)
            cls.inputs[name], cls.noise_inputs[name] = i0, i1
        cls.seconds = {"mitsuba_inputs": time.time() - t}

        t = time.time()
        cls.out = cls.dir / "out"
        proc = subprocess.run([str(C.delight_bin()), "recover", str(cls.scene), "--images", str(views),
                               "-o", str(cls.out), "--force", *RECOVER],
                              capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, proc.stderr
        cls.seconds["delight_recover"] = time.time() - t

        t = time.time()
        cls.recovered = mi.load_file(str(cls.out / "scene.xml"))  # as it is: no parameters
        cls.renders = {}
        for k, s in enumerate(cls.recovered.sensors()):
            cls.renders[s.id()] = [np.array(mi.render(cls.recovered, sensor=k, spp=SPP, seed=seed),
                                            dtype=np.float32)[:, :, :3] for seed in (SEEDS["render_a"], SEEDS["render_b"])]
        cls.seconds["mitsuba_rerenders"] = time.time() - t
        cls.results = {"res": RES, "spp": SPP, "seeds": SEEDS, "recover_options": RECOVER, "views": {}, "seconds": cls.seconds}

    @classmethod
    def tearDownClass(cls):
        with open(cls.dir / "roundtrip.json", "w") as f:
            json.dump(cls.results, f, indent=2)
        print(f"\nround trip: {json.dumps(cls.seconds)}; {cls.dir / 'roundtrip.json'}", file=sys.stderr)

    def test_1_scene_loads_with_float_textures(self):
        root = ET.parse(self.out / "scene.xml").getroot()
        files = {}
        for shape in root.iter("shape"):
            for tex in shape.iter("texture"):
                fn = [s.get("value") for s in tex.iter("string") if s.get("name") == "filename"]
                files[shape.get("id")] = fn[0] if fn else None
        for s in SOLVED:
            self.assertIn(s, files, f"{s} has no texture in OUT/scene.xml")
            self.assertTrue(files[s].endswith(".exr"), files[s])
            self.assertTrue((self.out / files[s]).is_file(), files[s])
        params = self.mi.traverse(self.recovered)
        for s in SOLVED:
            data = params[f"{s}.bsdf.reflectance.data"]
            self.assertIn("TensorXf", type(data).__name__, f"{s}: texture loaded as {type(data).__name__}")
            a = np.array(data)
            self.assertEqual(a.dtype, np.float32)
            self.assertEqual(a.shape[2], 3)
        self.assertEqual([s.id() for s in self.recovered.sensors()], VIEWS)

    def test_2_views_match_inputs(self):
        print(f"\n{'view':12s} {'mean err':>9s} {'bias':>8s} {'limit':>7s} {'pixel err':>10s} "
              f"{'noise':>7s} {'limit':>7s}", file=sys.stderr)
        for name in VIEWS:
            m = view_metrics(channel_mean(self.inputs[name]), channel_mean(self.noise_inputs[name]),
                             *[channel_mean(r) for r in self.renders[name]])
            self.results["views"][name] = m
            print(f"{name:12s} {100 * m['mean_rel_error']:8.3f}% {100 * m['mean_rel_bias']:+7.3f}% "
                  f"{100 * m['mean_limit']:6.3f}% {100 * m['pixel_rel_error']:9.3f}% "
                  f"{100 * m['pixel_noise']:6.3f}% {100 * m['pixel_limit']:6.3f}%", file=sys.stderr)
        for name, m in self.results["views"].items():
            with self.subTest(view=name):
                self.assertLessEqual(m["mean_rel_error"], m["mean_limit"], f"{name}: {m}")
                self.assertLessEqual(m["pixel_rel_error"], m["pixel_limit"], f"{name}: {m}")

    def test_3_adam_step(self):
        import mitsuba_env
        ok, why = mitsuba_env.check()
        self.results["llvm_ad_rgb"] = why
        if not ok:
            self.skipTest(f"no AD variant works here: {why}")
        env = dict(os.environ, DRJIT_LIBLLVM_PATH=mitsuba_env.configure())
        view = "front"
        proc = subprocess.run([sys.executable, str(HERE / "adam_step.py"), str(self.out / "scene.xml"), TEXTURED,
                               view, str(self.dir / "views" / f"{view}.exr"), "--lr", "1e-3"],
                              capture_output=True, text=True, env=env, timeout=600)
        self.assertEqual(proc.returncode, 0, proc.stderr[-3000:])
        r = json.loads(proc.stdout.strip().splitlines()[-1])
        self.results["adam"] = r
        before, after = np.array(r["loss_before"]), np.array(r["loss_after"])
        spread = float(before.std(ddof=1) / np.sqrt(len(before)))  # standard error of the mean loss
        print(f"\nAdam step on {r['key']} ({r['texture_shape']}, {r['texture_dtype']}), lr {r['lr']}: "
              f"loss {before.mean():.6g} -> {after.mean():.6g} (same seeds; the mean loss's seed-to-seed "
              f"standard error {spread:.3g}); gradient mean {r['grad_mean']:.3g}, |g| mean "
              f"{r['grad_abs_mean']:.3g}, at 0.8 x texture {r['grad_dark_mean']:.3g}; {r['seconds']:.1f} s",
              file=sys.stderr)
        self.assertEqual(r["texture_dtype"], "float32")
        self.assertTrue(r["grad_finite"] and r["grad_dark_finite"])
        self.assertGreater(r["grad_nonzero_fraction"], 0.5, "most texels get no gradient")
        self.assertGreater(r["texture_change_abs_mean"], 0.0, "the step changed nothing")
        # The step does not make the fit worse beyond noise...
        self.assertLessEqual(after.mean(), before.mean() + spread)
        # ...and the gradient means something: where the texture is too dark, it asks for more
        # albedo, much more clearly than at the recovered texture.
        self.assertLess(r["grad_dark_mean"], 0.0)
        self.assertGreater(abs(r["grad_dark_mean"]), 3 * abs(r["grad_mean"]))


def main():
    try:
        import mitsuba  # noqa: F401
    except Exception as e:  # noqa: BLE001
        print(f"skipped: mitsuba cannot be imported ({e})")
        sys.exit(C.SKIP)
    if not C.delight_bin().exists():
        print(f"skipped: delight not found at {C.delight_bin()} (set DELIGHT_BIN)")
        sys.exit(C.SKIP)
    result = unittest.main(exit=False, verbosity=2).result
    sys.exit(0 if result.wasSuccessful() else 1)


if __name__ == "__main__":
    main()
