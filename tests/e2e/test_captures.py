"""`delight bake` / `recover` with good and bad captures: which image belongs to which sensor,
and a clear one-line error with exit code 2 for each mistake (issue: captures)."""
import os
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

import numpy as np

SCENE = """<scene version="3.0.0">
    <shape type="rectangle" id="plane"><bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf></shape>
    <emitter type="point"><point name="position" value="0, 0, 2"/><rgb name="intensity" value="4"/></emitter>
    <sensor type="perspective" id="cam_a">
        <float name="fov" value="60"/>
        <transform name="to_world"><lookat origin="0.3, 0, 2.5" target="0, 0, 0" up="0, 1, 0"/></transform>
        <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="16"/><rfilter type="box"/></film>
    </sensor>
    <sensor type="perspective" id="cam_b">
        <float name="fov" value="60"/>
        <transform name="to_world"><lookat origin="-0.3, 0.2, 2.5" target="0, 0, 0" up="0, 1, 0"/></transform>
        <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="16"/><rfilter type="box"/></film>
    </sensor>
</scene>
"""


def bin_path():
    return os.environ["DELIGHT_BIN"]


def run(*args):
    return subprocess.run([bin_path(), *map(str, args)], capture_output=True, text=True, timeout=300)


def write_exr(path, img):
    import mitsuba as mi
    mi.set_variant("scalar_rgb")
    mi.Bitmap(np.ascontiguousarray(img, dtype=np.float32)).write(str(path))


class Captures(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.root = Path(cls.tmp.name)
        cls.scene = cls.root / "scene.xml"
        cls.scene.write_text(SCENE)
        cls.views = cls.root / "views"
        proc = run("render", cls.scene, "--spp", 16, "-o", cls.views, "-q")
        assert proc.returncode == 0, proc.stderr
        import mitsuba as mi
        mi.set_variant("scalar_rgb")
        cls.image = np.array(mi.Bitmap(str(cls.views / "cam_a.exr")))

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def folder(self, files):
        d = Path(tempfile.mkdtemp(dir=self.root))
        for name, img in files.items():
            write_exr(d / name, img)
        return d

    def bake(self, images, *extra):
        out = Path(tempfile.mkdtemp(dir=self.root)) / "out"
        return run("bake", self.scene, "--images", images, "-o", out, "--texture-size", 32, *extra), out

    def assert_input_error(self, proc, *needles):
        self.assertEqual(proc.returncode, 2, proc.stderr)
        lines = proc.stderr.strip().splitlines()
        self.assertEqual(len(lines), 1, lines)
        for n in needles:
            self.assertIn(n, lines[0])

    def test_good_captures_bake_and_recover(self):
        proc, out = self.bake(self.views)
        self.assertEqual(proc.returncode, 0, proc.stderr)
        for name in ["maps/plane_radiance.exr", "maps/plane_count.exr", "maps/plane_coverage.exr", "meshes/plane.obj"]:
            self.assertTrue((out / name).exists(), name)
        rec = Path(tempfile.mkdtemp(dir=self.root)) / "rec"
        proc = run("recover", self.scene, "--images", self.views, "-o", rec, "--texture-size", 32, "-q")
        self.assertEqual(proc.returncode, 0, proc.stderr)
        for name in ["textures/plane.exr", "textures/plane.png", "maps/plane_direct.exr", "maps/plane_indirect.exr",
                     "maps/plane_error.exr", "meshes/plane.obj", "scene.xml", "report.json"]:
            self.assertTrue((rec / name).exists(), name)
        # An existing output folder is refused without --force (usage error), accepted with it.
        again = run("recover", self.scene, "--images", self.views, "-o", rec, "--texture-size", 32, "-q")
        self.assertEqual(again.returncode, 1, again.stderr)
        self.assertIn("--force", again.stderr)
        # With --force, files of an earlier run that this one does not write stay, and are named.
        (rec / "textures" / "gone.exr").write_bytes(b"old")
        again = run("recover", self.scene, "--images", self.views, "-o", rec, "--texture-size", 32, "-q", "--force")
        self.assertEqual(again.returncode, 0, again.stderr)
        self.assertIn("1 file(s) of an earlier run left as they were (textures/gone.exr)", again.stderr)
        self.assertEqual((rec / "textures" / "gone.exr").read_bytes(), b"old")

    def test_opaque_non_diffuse_bsdfs_with_as_diffuse(self):
        # A roughplastic plane: refused, with the option named; recovered as diffuse with
        # --as-diffuse (warned, the output scene diffuse); glass is refused either way.
        d = Path(tempfile.mkdtemp(dir=self.root))
        plastic = d / "plastic.xml"
        plastic.write_text(SCENE.replace('<bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf>',
                                         '<bsdf type="roughplastic"><float name="alpha" value="0.3"/></bsdf>'))
        proc = run("recover", plastic, "--images", self.views, "-o", d / "a", "--texture-size", 32, "-q")
        self.assertEqual(proc.returncode, 2, proc.stderr)
        self.assertIn("'roughplastic' BSDF", proc.stderr)
        self.assertIn("--as-diffuse", proc.stderr)
        self.assertFalse((d / "a").exists())
        proc = run("recover", plastic, "--images", self.views, "-o", d / "b", "--texture-size", 32, "--as-diffuse")
        self.assertEqual(proc.returncode, 0, proc.stderr)
        self.assertIn("recovered as diffuse: plane", proc.stderr)
        self.assertTrue((d / "b" / "textures" / "plane.exr").exists())
        self.assertIn('type="diffuse"', (d / "b" / "scene.xml").read_text())
        glass = d / "glass.xml"
        glass.write_text(SCENE.replace('<bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf>',
                                       '<bsdf type="dielectric"/>'))
        proc = run("recover", glass, "--images", self.views, "-o", d / "c", "--texture-size", 32, "--as-diffuse", "-q")
        self.assertEqual(proc.returncode, 2, proc.stderr)
        self.assertIn("transmitting BSDFs cannot be read as diffuse", proc.stderr)

    def test_file_matching_no_sensor(self):
        d = self.folder({"cam_a.exr": self.image, "cam_c.exr": self.image})
        proc, _ = self.bake(d)
        self.assert_input_error(proc, "cam_c.exr", "matches no sensor")

    def test_size_differs_from_the_film(self):
        d = self.folder({"cam_a.exr": self.image[:8, :8]})
        proc, _ = self.bake(d)
        self.assert_input_error(proc, "cam_a.exr", "8x8", "16x16")

    def test_no_images(self):
        d = self.folder({})
        proc, _ = self.bake(d)
        self.assert_input_error(proc, "no images")

    def test_missing_sensor_image_warns(self):
        d = self.folder({"cam_b.exr": self.image})
        proc, _ = self.bake(d)
        self.assertEqual(proc.returncode, 0, proc.stderr)
        self.assertIn("'cam_a' has no image", proc.stderr)

    def test_nan_inf_negative_pixels_are_masked(self):
        img = self.image.copy()
        img[0, 0, 0] = np.nan
        img[1, 1, 1] = np.inf
        img[2, 2, 2] = -1.0
        d = self.folder({"cam_a.exr": img, "cam_b.exr": self.image})
        proc, _ = self.bake(d)
        self.assertEqual(proc.returncode, 0, proc.stderr)
        self.assertIn("3 pixel(s) with NaN, Inf, negative or huge (> 1e+30) values", proc.stderr)

    def test_override_names_an_unknown_sensor(self):
        proc, _ = self.bake(self.views, "--image", "nope=" + str(self.views / "cam_a.exr"))
        self.assertEqual(proc.returncode, 1, proc.stderr)
        self.assertIn("no sensor with id or index 'nope'", proc.stderr)

    def test_override_by_index_and_twice(self):
        # A sensor with an id is also its index; two --image for one sensor is a mistake (the
        # last one won, silently).
        a = str(self.views / "cam_a.exr")
        proc, _ = self.bake(self.views, "--image", "0=" + a)
        self.assertEqual(proc.returncode, 0, proc.stderr)
        proc, out = self.bake(self.views, "--image", "0=" + a, "--image", "cam_a=" + a)
        self.assertEqual(proc.returncode, 1, proc.stderr)
        self.assertIn("sensor 'cam_a' already has --image", proc.stderr)
        self.assertFalse(out.exists())

    def test_entries_named_like_images_but_not_files(self):
        # A folder, a named pipe or a broken link called cam_a.exr was skipped: cam_a went unused
        # with a warning. Now an error naming it, nothing written.
        for kind in ("folder", "pipe", "broken link"):
            with self.subTest(kind=kind):
                d = self.folder({"cam_b.exr": self.image})
                entry = d / "cam_a.exr"
                if kind == "folder":
                    entry.mkdir()
                elif kind == "pipe":
                    os.mkfifo(entry)
                else:
                    entry.symlink_to(d / "gone.exr")
                proc, out = self.bake(d)
                self.assert_input_error(proc, str(entry), "not a readable file")
                self.assertFalse(out.exists(), f"{out} was created")

    def test_override_naming_a_pipe_does_not_hang(self):
        # --image cam_a=PIPE blocked in open() for ever; TERM could not end it (timeout: 20 s).
        d = Path(tempfile.mkdtemp(dir=self.root))
        os.mkfifo(d / "pipe.exr")
        out = d / "out"
        proc = subprocess.run([bin_path(), "bake", str(self.scene), "--images", str(self.views), "--image",
                               f"cam_a={d / 'pipe.exr'}", "-o", str(out), "--texture-size", "32"],
                              capture_output=True, text=True, timeout=20)
        self.assertEqual(proc.returncode, 3, proc.stderr)
        lines = proc.stderr.strip().splitlines()
        self.assertEqual(len(lines), 1, lines)
        self.assertIn("pipe.exr: not a file", lines[0])
        self.assertFalse(out.exists(), f"{out} was created")

    def test_header_claiming_a_huge_image_is_refused(self):
        # A Radiance HDR header claiming 100000 x 100000 pixels: refused from the header (it was an
        # "internal error: std::bad_alloc", exit 4), naming the file.
        d = Path(tempfile.mkdtemp(dir=self.root))
        (d / "cam_a.hdr").write_bytes(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 100000 +X 100000\n" + bytes(64))
        proc, out = self.bake(d)
        self.assert_input_error(proc, "cam_a.hdr", "100000", "too large")
        self.assertFalse(out.exists(), f"{out} was created")

    def test_ids_with_paths_stay_inside_the_output(self):
        # Ids are free text: a shape '../../evil' wrote OUT/textures/../../evil.exr, outside OUT.
        # Files are named by the encoded id (%XX), render's views too, and recover finds them.
        root = Path(tempfile.mkdtemp(dir=self.root))
        scene = root / "deep" / "er" / "scene.xml"
        scene.parent.mkdir(parents=True)
        scene.write_text(SCENE.replace('id="plane"', 'id="../../evil"').replace('id="cam_a"', 'id="cams/a"'))
        views = root / "views"
        proc = run("render", scene, "--spp", 4, "-o", views, "-q")
        self.assertEqual(proc.returncode, 0, proc.stderr)
        self.assertEqual(sorted(p.name for p in views.iterdir()), ["cam_b.exr", "cams%2Fa.exr"])
        out = root / "deep" / "er" / "out"
        proc = run("recover", scene, "--images", views, "-o", out, "--texture-size", 32, "-q")
        self.assertEqual(proc.returncode, 0, proc.stderr)
        outside = [p for p in root.rglob("*") if p.is_file() and out not in p.parents and p != scene and p.parent != views]
        self.assertEqual(outside, [], "files written outside OUT")
        self.assertTrue((out / "textures" / "%2E.%2F..%2Fevil.exr").exists(), sorted(p.name for p in (out / "textures").iterdir()))
        rep = (out / "report.json").read_text()
        self.assertIn("cams/a", rep)  # both cameras were used
        self.assertIn("cam_b", rep)

    def test_output_folder_holding_the_inputs_is_refused(self):
        # `-o` the scene's own folder with --force replaced scene.xml (and the meshes) by the outputs.
        root = Path(tempfile.mkdtemp(dir=self.root))
        scene = root / "scene.xml"
        scene.write_text(SCENE)
        before = scene.read_bytes()
        for out in (root, self.views):
            with self.subTest(out=out):
                proc = run("recover", scene, "--images", self.views, "-o", out, "--force", "--texture-size", 32, "-q")
                self.assertEqual(proc.returncode, 1, proc.stderr)
                lines = proc.stderr.strip().splitlines()
                self.assertEqual(len(lines), 1, lines)
                self.assertIn("holds the input", lines[0])
        self.assertEqual(scene.read_bytes(), before)
        self.assertEqual(sorted(p.name for p in root.iterdir()), ["scene.xml"])

    def test_a_run_that_fails_leaves_no_empty_output(self):
        # --keep-uvs on a mesh without uvs fails at the atlas, after the output folders were made:
        # they went on existing, empty.
        root = Path(tempfile.mkdtemp(dir=self.root))
        (root / "quad.obj").write_text("v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nf 1 2 3 4\n")
        scene = root / "scene.xml"
        scene.write_text(SCENE.replace('<shape type="rectangle" id="plane">',
                                       '<shape type="obj" id="plane"><string name="filename" value="quad.obj"/>'))
        out = root / "out"
        proc = run("bake", scene, "--images", self.views, "-o", out, "--keep-uvs")
        self.assertEqual(proc.returncode, 2, proc.stderr)
        self.assertIn("no uvs to keep", proc.stderr)
        self.assertFalse(out.exists(), sorted(str(p) for p in out.rglob("*")) if out.exists() else None)

    def test_ldr_images_warn(self):
        import mitsuba as mi
        d = Path(tempfile.mkdtemp(dir=self.root))
        ldr = np.clip(self.image, 0, 1) ** (1 / 2.2)
        mi.Bitmap(np.ascontiguousarray(ldr, dtype=np.float32)).convert(
            mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.UInt8, True).write(str(d / "cam_a.png"))
        proc, _ = self.bake(d)
        self.assertEqual(proc.returncode, 0, proc.stderr)
        self.assertIn("decoded from sRGB", proc.stderr)

    def test_cut_short_images_are_one_line_input_errors(self):
        # A cut PNG made libpng print a line of its own first; a cut JPEG was read, its missing
        # rows grey, with no error at all (libjpeg only notes it).
        import mitsuba as mi
        ldr = np.ascontiguousarray(np.clip(self.image, 0, 1) ** (1 / 2.2), dtype=np.float32)
        for ext in ("png", "jpg", "exr"):
            d = Path(tempfile.mkdtemp(dir=self.root))
            path = d / f"cam_a.{ext}"
            bmp = mi.Bitmap(ldr if ext != "exr" else np.ascontiguousarray(self.image, dtype=np.float32))
            if ext != "exr":
                bmp = bmp.convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.UInt8, True)
            bmp.write(str(path))
            data = path.read_bytes()
            path.write_bytes(data[: len(data) * 6 // 10])
            proc, out = self.bake(d)
            self.assert_input_error(proc, str(path))
            self.assertFalse(out.exists(), f"{out} was created")

    def test_images_needing_more_memory_than_allowed_are_refused_up_front(self):
        # Before any image is read: 17 bytes a pixel against what is available, or --max-memory.
        proc, out = self.bake(self.views, "--max-memory", "0.000001")
        self.assertEqual(proc.returncode, 3, proc.stderr)
        lines = proc.stderr.strip().splitlines()
        self.assertEqual(len(lines), 1, lines)
        self.assertIn("held at once", lines[0])
        self.assertIn("--max-memory", lines[0])
        self.assertFalse(out.exists(), f"{out} was created")
        proc, out = self.bake(self.views, "--max-memory", "4")
        self.assertEqual(proc.returncode, 0, proc.stderr)


if __name__ == "__main__":
    if not os.environ.get("DELIGHT_BIN") or not os.path.exists(os.environ["DELIGHT_BIN"]):
        print("DELIGHT_BIN not set or missing: skipped")
        sys.exit(77)
    result = unittest.main(exit=False).result
    sys.exit(0 if result.wasSuccessful() else 1)
