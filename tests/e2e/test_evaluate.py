"""`delight evaluate`: recover a small scene rendered by `delight render` with known constant
albedos, evaluate it against the truth and the inputs, and check the numbers and the bad inputs
(one-line error, exit code 2 or 1, nothing written)."""
import json
import os
import shutil
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

TRUE_RHO = {"floor": "0.6, 0.4, 0.2", "wall": "0.3, 0.5, 0.7", "side": "0.7, 0.7, 0.7"}

SCENE = """<scene version="3.0.0">
    <shape type="rectangle" id="floor">
        <transform name="to_world"><rotate x="1" angle="-90"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="{floor}"/></bsdf></shape>
    <shape type="rectangle" id="wall">
        <transform name="to_world"><translate z="-1"/><translate y="1"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="{wall}"/></bsdf></shape>
    {side_shape}
    <emitter type="point"><point name="position" value="0.2, 1.2, 0.5"/><rgb name="intensity" value="3"/></emitter>
    <sensor type="perspective" id="cam_a">
        <float name="fov" value="60"/>
        <transform name="to_world"><lookat origin="0.2, 1.0, 3.0" target="0, 0.5, -0.5" up="0, 1, 0"/></transform>
        <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="32"/><rfilter type="box"/></film>
    </sensor>
    <sensor type="perspective" id="cam_b">
        <float name="fov" value="60"/>
        <transform name="to_world"><lookat origin="-0.6, 1.6, 2.4" target="0, 0.3, -0.5" up="0, 1, 0"/></transform>
        <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="32"/><rfilter type="box"/></film>
    </sensor>
    <sensor type="perspective" id="cam_c">
        <float name="fov" value="60"/>
        <transform name="to_world"><lookat origin="0.8, 0.6, 2.6" target="0, 0.6, -0.8" up="0, 1, 0"/></transform>
        <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="32"/><rfilter type="box"/></film>
    </sensor>
</scene>
"""
SIDE = """<shape type="rectangle" id="side">
        <transform name="to_world"><rotate y="1" angle="90"/><translate x="-1" y="1"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="{side}"/></bsdf></shape>"""


def scene_text(rho, with_side=True):
    return SCENE.format(side_shape=SIDE.format(**rho) if with_side else "", **rho)


def run(*args, cwd=None):
    return subprocess.run([os.environ["DELIGHT_BIN"], *map(str, args)], capture_output=True, text=True, timeout=300,
                          cwd=cwd)


class Evaluate(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        root = cls.root = Path(cls.tmp.name)
        (root / "truth.xml").write_text(scene_text(TRUE_RHO))
        (root / "scene.xml").write_text(scene_text({k: "0.5" for k in TRUE_RHO}))
        (root / "truth_no_side.xml").write_text(scene_text(TRUE_RHO, with_side=False))
        proc = run("render", root / "truth.xml", "--spp", 256, "-o", root / "views", "-q")
        assert proc.returncode == 0, proc.stderr
        cls.rec = root / "rec"
        proc = run("recover", root / "scene.xml", "--images", root / "views", "-o", cls.rec, "--texture-size", 32, "-q")
        assert proc.returncode == 0, proc.stderr

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def fresh_copy(self):
        d = Path(tempfile.mkdtemp(dir=self.root)) / "rec"
        shutil.copytree(self.rec, d)
        return d

    def assert_error(self, proc, code, out, *needles):
        self.assertEqual(proc.returncode, code, proc.stderr)
        lines = proc.stderr.strip().splitlines()
        self.assertEqual(len(lines), 1, lines)
        for n in needles:
            self.assertIn(n, lines[0])
        self.assertFalse((out / "evaluation.json").exists())
        self.assertFalse((out / "eval").exists())

    def test_numbers_are_sane(self):
        out = self.fresh_copy()
        proc = run("evaluate", out, "--truth", self.root / "truth.xml", "--spp", 64, "--views", "-q",
                   "--region", "cam_a:4,4,8,8")
        self.assertEqual(proc.returncode, 0, proc.stderr)
        self.assertIn("albedo vs truth", proc.stdout)
        ev = json.loads((out / "evaluation.json").read_text())
        self.assertEqual(ev["spp"], 64)
        # Albedo: every shape matched triangle by triangle, observed texels well recovered.
        # Measured (256 spp inputs, 32² textures): observed mean 1.9 %, per shape 1.7–2.1 %, wall bias −1.8 %;
        # the placeholder 0.5 (nothing recovered) would be 17–67 % off.
        obs = ev["albedo"]["observed"]
        self.assertGreater(obs["texels"], 500)
        self.assertLess(obs["mean"], 0.04)
        self.assertLess(obs["median"], obs["p95"] + 1e-12)
        self.assertLessEqual(obs["p95"], obs["max"])
        self.assertLess(abs(obs["per_channel"]["luminance"]["ratio_bias"]), 0.03)
        for shape in TRUE_RHO:
            a = ev["shapes"][shape]["albedo"]
            self.assertEqual(a["match"], "triangles")
            self.assertEqual(a["unmatched"], 0)
            self.assertGreater(a["observed"]["texels"], 50, shape)
            self.assertLess(a["observed"]["mean"], 0.05, shape)
            true_r = float(TRUE_RHO[shape].split(",")[0])
            self.assertAlmostEqual(a["observed"]["per_channel"]["r"]["mean_true"], true_r, places=5)
        # Re-render: unbiased to a few percent, noise accounted for.
        rr = ev["rerender"]
        self.assertEqual(rr["views"], 3)
        self.assertLess(abs(rr["bias"]), 0.03)
        self.assertGreater(rr["psnr"], 20)
        self.assertEqual(sorted(ev["views"]), ["cam_a", "cam_b", "cam_c"])
        for v in ev["views"].values():
            self.assertLess(v["mean_rel_error"], 0.25)
            self.assertGreater(v["noise_rel_error"], 0)
            self.assertLess(v["block_rel_error"], v["mean_rel_error"])
        # Regions: the one given, then none of the defaults.
        self.assertEqual(len(ev["regions"]), 1)
        reg = ev["regions"][0]
        self.assertEqual((reg["kind"], reg["rect"], reg["pixels"]), ("rect", [4, 4, 8, 8], 64))
        self.assertLess(abs(reg["rel_mean_luminance"]), 0.05)
        self.assertLess(abs(reg["dx"]), 0.01)
        for name in ["eval/cam_a_render.exr", "views/cam_b_albedo.exr", "views/cam_b_shading.exr", "views/cam_c_error.png"]:
            self.assertTrue((out / name).exists(), name)

    def test_default_regions_and_no_truth(self):
        out = self.fresh_copy()
        proc = run("evaluate", out, "--spp", 4, "-q")
        self.assertEqual(proc.returncode, 0, proc.stderr)
        ev = json.loads((out / "evaluation.json").read_text())
        self.assertNotIn("albedo", ev)
        self.assertIsNone(ev["truth"])
        shapes = sorted(r["shape"] for r in ev["regions"])
        self.assertEqual(shapes, sorted(TRUE_RHO))
        for r in ev["regions"]:
            self.assertTrue(r["default"])
            self.assertGreater(r["pixels"], 0)
        # --no-render: albedo only.
        proc = run("evaluate", out, "--truth", self.root / "truth.xml", "--no-render", "-q")
        self.assertEqual(proc.returncode, 0, proc.stderr)
        ev = json.loads((out / "evaluation.json").read_text())
        self.assertIn("albedo", ev)
        self.assertNotIn("rerender", ev)

    def test_one_sample_noise_is_unknown(self):
        # At --spp 1 a pixel's one sample says nothing of its noise: null (n/a), where it read 0.
        out = self.fresh_copy()
        proc = run("evaluate", out, "--spp", 1, "-q")
        self.assertEqual(proc.returncode, 0, proc.stderr)
        ev = json.loads((out / "evaluation.json").read_text())
        for v in list(ev["views"].values()) + [ev["rerender"]]:
            for k in ["noise_rel_error", "psnr_noise", "block_noise_rel_error"]:
                self.assertIsNone(v[k], k)
            self.assertGreater(v["mean_rel_error"], 0)
        # render --variance would write a variance of 0 there: refused before anything is written.
        target = self.root / "one_spp"
        proc = run("render", self.root / "truth.xml", "--spp", 1, "--variance", "-o", target)
        self.assertEqual(proc.returncode, 1, proc.stderr)
        self.assertEqual(len(proc.stderr.strip().splitlines()), 1, proc.stderr)
        self.assertIn("--spp 2", proc.stderr)
        self.assertFalse(target.exists())

    def test_truth_without_albedo_is_named(self):
        # The truth's side a metal, its floor an emitter: nothing to compare their albedo with. They
        # were counted silently (as 0 observed texels); now each gets a warning and is left out.
        out = self.fresh_copy()
        text = scene_text(TRUE_RHO).replace('<bsdf type="diffuse"><rgb name="reflectance" value="0.7, 0.7, 0.7"/></bsdf>',
                                            '<bsdf type="conductor"/>')
        text = text.replace('<bsdf type="diffuse"><rgb name="reflectance" value="0.6, 0.4, 0.2"/></bsdf>',
                            '<emitter type="area"><rgb name="radiance" value="1"/></emitter>')
        (self.root / "truth_odd.xml").write_text(text)
        proc = run("evaluate", out, "--truth", self.root / "truth_odd.xml", "--no-render")
        self.assertEqual(proc.returncode, 0, proc.stderr)
        warnings = [l for l in proc.stderr.splitlines() if "warning" in l]
        self.assertTrue(any("'side' has a 'conductor' BSDF" in l for l in warnings), warnings)
        self.assertTrue(any("'floor' is an emitter" in l for l in warnings), warnings)
        ev = json.loads((out / "evaluation.json").read_text())
        self.assertEqual(sorted(ev["shapes"]), ["wall"])
        # A coverage map holding what no coverage state is: refused, naming the file.
        bad = self.fresh_copy()
        cov = bad / "maps" / "wall_coverage.exr"
        self.assertEqual(run("render", self.root / "truth.xml", "--spp", 1, "--sensor", "cam_a", "-o", cov, "-q").returncode, 0)
        self.assert_error(run("evaluate", bad, "--truth", self.root / "truth.xml", "--no-render"), 2, bad, "wall_coverage.exr",
                          "not a coverage state")

    def test_a_failed_run_keeps_the_previous_evaluation_whole(self):
        # --views where OUT/views is a file: that failed after every re-render had been replaced,
        # and left the old evaluation.json describing other renders. Now it fails first.
        out = self.fresh_copy()
        self.assertEqual(run("evaluate", out, "--spp", 2, "--seed", 1, "-q").returncode, 0)
        before = {p.name: p.read_bytes() for p in [out / "evaluation.json", *sorted((out / "eval").iterdir())]}
        shutil.rmtree(out / "views", ignore_errors=True)
        (out / "views").write_text("a file")
        proc = run("evaluate", out, "--spp", 4, "--seed", 2, "--views", "-q")
        self.assertEqual(proc.returncode, 3, proc.stderr)
        self.assertIn("views", proc.stderr)
        after = {p.name: p.read_bytes() for p in [out / "evaluation.json", *sorted((out / "eval").iterdir())]}
        self.assertEqual(after, before)

    def test_bad_inputs(self):
        out = self.fresh_copy()
        truth = self.root / "truth.xml"
        self.assert_error(run("evaluate", out, "--truth", truth, "--region", "cam_a:shape=nope"), 2, out, "nope")
        self.assert_error(run("evaluate", out, "--truth", truth, "--region", "cam_a:20,20,16,8"), 2, out, "outside", "32x32")
        self.assert_error(run("evaluate", out, "--truth", truth, "--region", "cam_z:0,0,4,4"), 1, out, "cam_z")
        self.assert_error(run("evaluate", out, "--region", "cam_a:1,2,3"), 1, out, "cam_a:1,2,3")
        self.assert_error(run("evaluate", out, "--truth", self.root / "truth_no_side.xml"), 2, out, "truth_no_side.xml",
                          "'side'")
        self.assert_error(run("evaluate", out, "--truth", self.root / "nothing.xml"), 2, out, "nothing.xml")
        # x + w beyond int wrapped around and passed the bounds check (a 0-pixel region, exit 0).
        self.assert_error(run("evaluate", out, "--truth", truth, "--region", "cam_a:1,0,2147483647,1"), 2, out, "outside")
        # A report.json of the wrong shape was an "internal error" (a JSON type error, exit 4).
        for text in ("[]", '{"captures": 5, "options": []}', '{"images": 7}'):
            with self.subTest(report=text):
                bad = self.fresh_copy()
                (bad / "report.json").write_text(text)
                self.assert_error(run("evaluate", bad, "--truth", truth), 2, bad, "report.json")
        # A capture listed twice was blamed on --image (not given) with exit 1; the fault is report.json's.
        dup = self.fresh_copy()
        rep = json.loads((dup / "report.json").read_text())
        rep["captures"].append(rep["captures"][0])
        (dup / "report.json").write_text(json.dumps(rep))
        self.assert_error(run("evaluate", dup), 2, dup, "report.json", "twice", rep["captures"][0]["sensor"])
        (out / "report.json").unlink()
        self.assert_error(run("evaluate", out), 2, out, "report.json")
        self.assert_error(run("evaluate", self.root / "missing"), 2, self.root / "missing", "missing")


if __name__ == "__main__":
    if not os.environ.get("DELIGHT_BIN") or not os.path.exists(os.environ["DELIGHT_BIN"]):
        print("DELIGHT_BIN not set or missing: skipped")
        sys.exit(77)
    result = unittest.main(exit=False).result
    sys.exit(0 if result.wasSuccessful() else 1)
