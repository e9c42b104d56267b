"""OUT/report.html (issue 6): written by `delight recover` and `delight report OUT`, one
self-contained file (every image a data: URI, no scripts, no links), well-formed HTML that names
every shape, shows evaluation.json's sections when it exists and says "not evaluated" when it does
not, and renders to a real page in headless Chromium (pixels checked, screenshot kept in
$DELIGHT_WORK/report/). A report that cannot be written leaves the other outputs and exits 3.

Exit 77 (skip) only when chromium is absent, after every other check has passed."""
import base64
import json
import os
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import time
import unittest
from html.parser import HTMLParser
from pathlib import Path

import numpy as np

SKIP = 77

# A floor and a wall under a point light, two small views: recover takes about a second.
SCENE = """<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="4"/></integrator>
    <shape type="rectangle" id="floor">
        <transform name="to_world"><rotate x="1" angle="-90"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.7, 0.6, 0.3"/></bsdf>
    </shape>
    <shape type="rectangle" id="wall">
        <transform name="to_world"><translate z="-1"/><translate y="1"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.2, 0.4, 0.7"/></bsdf>
    </shape>
    <emitter type="point"><point name="position" value="0.3, 1.2, 0.6"/><rgb name="intensity" value="3"/></emitter>
    <sensor type="perspective" id="left">
        <float name="fov" value="60"/>
        <transform name="to_world"><lookat origin="-0.8, 1.0, 2.2" target="0, 0.4, -0.3" up="0, 1, 0"/></transform>
        <film type="hdrfilm"><integer name="width" value="64"/><integer name="height" value="48"/><rfilter type="box"/></film>
    </sensor>
    <sensor type="perspective" id="right">
        <float name="fov" value="60"/>
        <transform name="to_world"><lookat origin="0.9, 1.3, 2.0" target="0, 0.3, -0.3" up="0, 1, 0"/></transform>
        <film type="hdrfilm"><integer name="width" value="64"/><integer name="height" value="48"/><rfilter type="box"/></film>
    </sensor>
</scene>
"""
SHAPES = ["floor", "wall"]
VIEWS = ["left", "right"]
RECOVER = ["--solver", "paper", "--iterations", "4", "--photons", "3e5", "--texture-size", "64",
           "--direct-samples", "256", "-q"]

# evaluation.json as `delight evaluate` is planned to write it (every field is optional to the report).
EVALUATION = {
    "albedo": {"observed": {"mean": 0.0123, "median": 0.0101, "p95": 0.0345, "max": 0.2, "texels": 5800},
               "filled": {"mean": 0.0456, "median": 0.04, "p95": 0.11, "max": 0.5, "texels": 2300}},
    "shapes": {s: {"albedo": {"observed": {"mean": 0.011 + k / 1000, "median": 0.01, "p95": 0.03, "max": 0.2,
                                           "texels": 2900, "per_channel": {"mean": [0.01, 0.012, 0.014]}},
                              "filled": {"mean": 0.04, "median": 0.04, "p95": 0.1, "max": 0.4, "texels": 1100}}}
               for k, s in enumerate(SHAPES)},
    "rerender": {"mean_rel_error": 0.0087, "psnr": 41.25},
    "views": {v: {"mean_rel_error": 0.0081 + k / 1000, "psnr": 40.5 + k, "rel_bias": -0.0012} for k, v in enumerate(VIEWS)},
    "regions": [
        {"view": "left", "region": [10, 10, 20, 20], "pixels": 400,
         "original": {"mean_luminance": 0.392047, "std_luminance": 0.01, "mean_rgb": [0.415489, 0.417419, 0.0716505],
                      "xy": [0.391717, 0.460432]},
         "rerendered": {"mean_luminance": 0.391723, "std_luminance": 0.011, "mean_rgb": [0.415, 0.417, 0.0716],
                        "xy": [0.391720, 0.460430]}},
        {"view": "right", "region": "wall centre", "pixels": 144,
         "original": {"mean_luminance": 0.0893196, "xy": [0.562333, 0.38754]},
         "rerendered": {"mean_luminance": 0.089252}},
    ],
}

STATE_GREEN = (61, 158, 97)   # coverage "observed" (state_colour(1) in src/report/picture.cpp)
HEADER_BLUE = (31, 43, 61)    # the page header (#1f2b3d)


def delight(*args, timeout=300):
    return subprocess.run([os.environ.get("DELIGHT_BIN", "/work/main/build/delight"), *map(str, args)],
                          capture_output=True, text=True, timeout=timeout)


def work_dir() -> Path:
    p = Path(os.environ.get("DELIGHT_WORK", "/tmp/delight-tests")) / "report"
    p.mkdir(parents=True, exist_ok=True)
    return p


def mitsuba():
    import mitsuba as mi
    mi.set_variant("scalar_rgb")
    return mi


def write_exr(path, img):
    mitsuba().Bitmap(np.ascontiguousarray(img, dtype=np.float32)).write(str(path))


def read_image(path) -> np.ndarray:
    return np.array(mitsuba().Bitmap(str(path)))


VOID = {"area", "base", "br", "col", "embed", "hr", "img", "input", "link", "meta", "source", "track", "wbr"}
SVG_LEAVES = {"line", "rect", "circle", "polyline", "path", "stop"}


class Page(HTMLParser):
    """Collects the elements and checks that every element closes in order."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.stack, self.errors, self.imgs, self.ids, self.refs = [], [], [], set(), []
        self.tags = {}
        self.text = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags[tag] = self.tags.get(tag, 0) + 1
        if "id" in a:
            if a["id"] in self.ids:
                self.errors.append(f"duplicate id {a['id']}")
            self.ids.add(a["id"])
        for k in ("src", "href", "xlink:href", "action", "data", "poster"):
            if k in a:
                self.refs.append((tag, k, a[k]))
        if tag == "img":
            self.imgs.append(a)
        if tag not in VOID:
            self.stack.append(tag)

    def handle_startendtag(self, tag, attrs):
        # <line .../> inside SVG: a complete element.
        self.handle_starttag(tag, attrs)
        if tag not in VOID and self.stack and self.stack[-1] == tag:
            self.stack.pop()

    def handle_endtag(self, tag):
        if not self.stack or self.stack[-1] != tag:
            self.errors.append(f"</{tag}> closes <{self.stack[-1] if self.stack else None}>")
            if tag in self.stack:
                while self.stack and self.stack.pop() != tag:
                    pass
            return
        self.stack.pop()

    def handle_data(self, data):
        self.text.append(data)


def parse(html: str) -> Page:
    p = Page()
    p.feed(html)
    p.close()
    if p.stack:
        p.errors.append(f"unclosed: {p.stack}")
    p.text = re.sub(r"\s+", " ", "".join(p.text))
    return p


def png_size(data: bytes):
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    w, h = struct.unpack(">II", data[16:24])
    return w, h


class Report(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.t0 = time.time()
        cls.tmp = tempfile.TemporaryDirectory()
        cls.root = Path(cls.tmp.name)
        (cls.root / "scene.xml").write_text(SCENE)
        proc = delight("render", cls.root / "scene.xml", "--spp", 32, "-o", cls.root / "views", "-q")
        assert proc.returncode == 0, proc.stderr
        cls.out = cls.root / "out"
        proc = delight("recover", cls.root / "scene.xml", "--images", cls.root / "views", "-o", cls.out, *RECOVER)
        assert proc.returncode == 0, proc.stderr
        cls.html = (cls.out / "report.html").read_text(encoding="utf-8")
        cls.page = parse(cls.html)
        cls.rep = json.loads((cls.out / "report.json").read_text())

        # The same output, evaluated: a made-up evaluation.json, re-renders and one-colour views.
        cls.ev = cls.root / "evaluated"
        shutil.copytree(cls.out, cls.ev)
        (cls.ev / "evaluation.json").write_text(json.dumps(EVALUATION))
        (cls.ev / "eval").mkdir()
        (cls.ev / "views").mkdir()
        for v in VIEWS:
            img = read_image(cls.root / "views" / f"{v}.exr")[:, :, :3]
            ramp = np.linspace(0.9, 1.1, img.shape[1], dtype=np.float32)[None, :, None]
            write_exr(cls.ev / "eval" / f"{v}_render.exr", img * ramp)
            write_exr(cls.ev / "views" / f"{v}_albedo.exr", np.full_like(img, 0.5))
            write_exr(cls.ev / "views" / f"{v}_shading.exr", img * 2)
        proc = delight("report", cls.ev)
        assert proc.returncode == 0, proc.stderr
        cls.ev_html = (cls.ev / "report.html").read_text(encoding="utf-8")
        cls.ev_page = parse(cls.ev_html)

    @classmethod
    def tearDownClass(cls):
        print(f"\nreport tests: {time.time() - cls.t0:.1f} s", file=sys.stderr)
        cls.tmp.cleanup()

    def check_self_contained(self, html, page):
        self.assertIsNone(re.search(r"https?://", html, re.I), "a network address in the report")
        self.assertIsNone(re.search(r"\bfile:", html, re.I), "a file: reference in the report")
        self.assertNotIn("<script", html.lower())
        self.assertNotIn("<link", html.lower())
        self.assertNotIn("url(", html.lower())
        self.assertNotIn("@import", html.lower())
        for tag, attr, val in page.refs:
            if tag == "img" and attr == "src":
                self.assertTrue(val.startswith("data:image/png;base64,"), val[:60])
            else:
                self.assertTrue(val.startswith("#"), f"<{tag} {attr}={val[:60]}>")
                self.assertIn(val[1:], page.ids, f"link to a missing anchor {val}")

    def test_self_contained(self):
        self.check_self_contained(self.html, self.page)
        self.check_self_contained(self.ev_html, self.ev_page)

    def test_well_formed(self):
        for page in (self.page, self.ev_page):
            self.assertEqual(page.errors, [])
            self.assertEqual(page.tags.get("html"), 1)
            self.assertGreaterEqual(page.tags.get("svg", 0), 3)  # two convergence plots + timings

    def test_images_decode_and_fit(self):
        for page in (self.page, self.ev_page):
            self.assertGreaterEqual(len(page.imgs), 5 * len(SHAPES) + len(VIEWS))
            for a in page.imgs:
                data = base64.b64decode(a["src"].split(",", 1)[1], validate=True)
                w, h = png_size(data)
                self.assertEqual((w, h), (int(a["width"]), int(a["height"])), a.get("alt"))
                self.assertLessEqual(max(w, h), 512)
                self.assertTrue(a.get("alt"))

    def test_every_shape_and_view(self):
        for s in SHAPES:
            self.assertIn(f"shape-{s}", self.page.ids)
            for what in ("albedo", "atlas", "radiance", "coverage", "error"):
                self.assertTrue(any(a.get("alt") == f"{s} {what}" for a in self.page.imgs), f"{s} {what}")
        for v in VIEWS:
            self.assertTrue(any(a.get("alt") == f"{v} input" for a in self.page.imgs), v)

    def test_convergence_follows_report_json(self):
        its = self.rep["iterations"]
        self.assertEqual(len(its), 4)
        # Each iteration's mean L error, as the table prints it, and a plotted point per iteration.
        for it in its:
            self.assertIn(f"{100 * it['mean_rel_L_error']:.3g} %", self.page.text)
        lines = re.findall(r'<polyline points="([^"]*)"', self.html)
        self.assertGreaterEqual(len(lines), 4)
        self.assertEqual(len(lines[0].split()), len(its))
        for stage in ("load", "bvh", "atlas", "bake", "direct", "solve", "write"):
            self.assertIn(stage, self.page.text)

    def test_not_evaluated_is_said(self):
        self.assertIn("not evaluated; run delight evaluate", self.page.text)
        self.assertNotIn("0.392047", self.page.text)

    def test_evaluation_sections(self):
        t = self.ev_page.text
        self.assertNotIn("not evaluated", t)
        dy = f"{100 * (0.391723 - 0.392047) / 0.392047:+.3f} %"
        for v in ("0.392047", "0.391723", "0.3917, 0.4604", "0.0893196", dy, "41.25", "0.0087"):
            self.assertIn(v, t)
        for v in VIEWS:
            for what in ("input", "re-render", "difference", "albedo view", "shading view"):
                self.assertTrue(any(a.get("alt") == f"{v} {what}" for a in self.ev_page.imgs), f"{v} {what}")
        for s in SHAPES:
            self.assertIn(f"{EVALUATION['shapes'][s]['albedo']['observed']['mean']:.4g}", t)

    def test_report_command_errors(self):
        proc = delight("report", self.root / "nowhere")
        self.assertEqual(proc.returncode, 2, proc.stderr)
        self.assertEqual(len(proc.stderr.strip().splitlines()), 1, proc.stderr)
        self.assertIn("report.json", proc.stderr)
        # A report.json that is a folder gave "internal error" (exit 4); one that is no report
        # of recover ([] or fields of other types) an empty report with exit 0.
        good = json.loads((self.out / "report.json").read_text())
        for name, content, says in (("folder", None, "not a file"), ("array", "[]", "not a JSON object"),
                                    ("scene_number", dict(good, scene=5), '"scene" is not a string'),
                                    ("shapes_list", dict(good, shapes=[]), '"shapes" is not an object'),
                                    ("size_text", dict(good, shapes={k: dict(v, texture_size="64") for k, v in good["shapes"].items()}),
                                     '"texture_size" of shape')):
            with self.subTest(case=name):
                d = self.root / f"bad_report_{name}"
                d.mkdir(exist_ok=True)
                if content is None:
                    (d / "report.json").mkdir(exist_ok=True)
                else:
                    (d / "report.json").write_text(content if isinstance(content, str) else json.dumps(content))
                proc = delight("report", d)
                self.assertEqual(proc.returncode, 2, proc.stderr)
                self.assertEqual(len(proc.stderr.strip().splitlines()), 1, proc.stderr)
                self.assertIn(says, proc.stderr)
                self.assertFalse((d / "report.html").exists())

    def test_failed_report_keeps_other_outputs(self):
        out = self.root / "blocked"
        (out / "report.html").mkdir(parents=True)  # a folder where the file must go
        proc = delight("recover", self.root / "scene.xml", "--images", self.root / "views", "-o", out, "--force", *RECOVER)
        self.assertEqual(proc.returncode, 3, proc.stderr)
        self.assertIn("report.html not written", proc.stderr)
        for f in ["report.json", "scene.xml"] + [f"textures/{s}.exr" for s in SHAPES] + [f"meshes/{s}.obj" for s in SHAPES]:
            self.assertTrue((out / f).is_file(), f)

    def test_browser_renders_it(self):
        chromium = shutil.which("chromium") or shutil.which("chromium-browser")
        if not chromium:
            type(self).chromium_missing = True
            self.skipTest("chromium not installed (tools/setup.sh installs it)")
        # The plain report at the size a person's first screen shows; the evaluated one is longer
        # (its tables come first), so its window reaches its maps too.
        for name, folder, height in (("report", self.out, 2000), ("report_evaluated", self.ev, 6000)):
            shot = work_dir() / f"{name}_screenshot.png"
            if shot.exists():
                shot.unlink()
            with tempfile.TemporaryDirectory() as profile:
                proc = subprocess.run(
                    [chromium, "--headless", "--disable-gpu", "--no-sandbox", "--hide-scrollbars",
                     f"--user-data-dir={profile}", f"--screenshot={shot}", f"--window-size=1280,{height}",
                     (folder / "report.html").resolve().as_uri()],
                    capture_output=True, text=True, timeout=120)
            self.assertTrue(shot.is_file(), proc.stderr[-2000:])
            img = read_image(shot)[:, :, :3].astype(np.int32)
            self.assertEqual(img.shape[:2], (height, 1280))
            self.assertGreater(img.std(), 20.0, "the page looks blank")
            q = img >> 3  # 5 bits per channel, packed into one key per pixel
            distinct = len(np.unique((q[:, :, 0] << 10) | (q[:, :, 1] << 5) | q[:, :, 2]))
            self.assertGreater(distinct, 200, f"only {distinct} distinct colours")
            # The header was styled, and the embedded images were decoded and drawn: the coverage
            # maps of the first shape are on the first screen.
            near = lambda c, tol: np.all(np.abs(img - np.array(c)) <= tol, axis=2)
            self.assertGreater(near(HEADER_BLUE, 3)[:60].mean(), 0.5, "header not styled")
            self.assertGreater(near(STATE_GREEN, 4).sum(), 2000, "coverage map not drawn")
            print(f"screenshot: {shot} ({distinct} colours)", file=sys.stderr)


if __name__ == "__main__":
    Report.chromium_missing = False
    result = unittest.main(exit=False, verbosity=2).result
    if not result.wasSuccessful():
        sys.exit(1)
    sys.exit(SKIP if Report.chromium_missing else 0)
