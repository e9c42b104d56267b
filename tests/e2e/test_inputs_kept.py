"""Inputs are never written over, a failed run leaves no half-written output, and what a sweep of
bad inputs (2026-12-21) found accepted or crashing is refused in one line with the right exit code.
Small generated scenes (a floor, a box and a ceiling light, two 24x24 views rendered by delight)."""
import hashlib
import json
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

FAST = ["--texture-size", "32", "--gather-samples", "16", "--direct-samples", "16", "-q"]

SENSOR = """  <sensor type="perspective"{id}>
    <float name="fov" value="60"/>
    <transform name="to_world"><lookat origin="{o}" target="0, 0, 0" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="1"/></sampler>
    <film type="hdrfilm"><integer name="width" value="24"/><integer name="height" value="24"/><rfilter type="box"/></film>
  </sensor>
"""
SHAPES = """  <bsdf type="diffuse" id="grey">{reflectance}</bsdf>
  <shape type="rectangle" id="floor">
    <transform name="to_world"><rotate x="1" angle="-90"/><scale value="2"/></transform><ref id="grey"/>
  </shape>
  <shape type="cube" id="box">
    <transform name="to_world"><scale value="0.4"/><translate y="0.4"/></transform><ref id="grey"/>
  </shape>
"""
LIGHT = """  <shape type="rectangle" id="light">
    <transform name="to_world"><rotate x="1" angle="90"/><scale value="0.5"/><translate y="2"/></transform>
    <emitter type="area"><rgb name="radiance" value="{radiance}"/></emitter>
  </shape>
"""


def scene_xml(sensors=('id="cam_a"', 'id="cam_b"'), reflectance='<rgb name="reflectance" value="0.5"/>', radiance="8",
              extra="", light=True):
    origins = ["0, 3, 3", "3, 2.5, -1", "-3, 2.5, -1"]
    body = "".join(SENSOR.format(id=(" " + s) if s else "", o=origins[i % 3]) for i, s in enumerate(sensors))
    body += SHAPES.format(reflectance=reflectance) + (LIGHT.format(radiance=radiance) if light else "") + extra
    return '<scene version="3.0.0">\n' + body + "</scene>\n"


def digest(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


class InputsKept(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.bin = os.environ["DELIGHT_BIN"]
        cls.tmp = Path(tempfile.mkdtemp(prefix="delight-inputs-kept-", dir=os.environ.get("DELIGHT_WORK") or None))
        # Views of the plain scene, shared by the cases that only need images.
        cls.base = cls.tmp / "base"
        cls.base.mkdir()
        (cls.base / "scene.xml").write_text(scene_xml())
        proc = cls.run_delight("render", str(cls.base / "scene.xml"), "-o", str(cls.base / "views"), "--spp", "1", "-q")
        assert proc.returncode == 0, proc.stderr

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    @classmethod
    def run_delight(cls, *args):
        return subprocess.run([cls.bin, *args], capture_output=True, text=True, timeout=300)

    def case(self, name):
        d = self.tmp / name
        d.mkdir()
        return d

    def assert_one_line(self, proc, code, *substrings):
        self.assertEqual(proc.returncode, code, proc.stderr)
        lines = proc.stderr.strip().splitlines()
        self.assertEqual(len(lines), 1, f"expected one line on stderr, got {lines!r}")
        for s in substrings:
            self.assertIn(s, lines[0])
        self.assertNotIn("internal error", lines[0])

    def test_recover_refuses_to_write_over_an_included_file(self):
        # The shapes lived in OUT/part.xml, included by top.xml: recover -o OUT --force replaced
        # that input with its own scene.xml (the check listed scene, meshes, BSDF bitmaps, images).
        d = self.case("include")
        (d / "out").mkdir()
        (d / "out" / "scene.xml").write_text('<scene version="3.0.0">\n' + SHAPES.format(
            reflectance='<rgb name="reflectance" value="0.5"/>') + LIGHT.format(radiance="8") + "</scene>\n")
        top = scene_xml(extra="").replace(SHAPES.format(reflectance='<rgb name="reflectance" value="0.5"/>'), "")
        top = top.replace(LIGHT.format(radiance="8"), '  <include filename="out/scene.xml"/>\n')
        (d / "top.xml").write_text(top)
        before = digest(d / "out" / "scene.xml")
        proc = self.run_delight("recover", str(d / "top.xml"), "--images", str(self.base / "views"), "-o", str(d / "out"),
                                "--force", *FAST)
        self.assert_one_line(proc, 1, "out/scene.xml", "choose another -o")
        self.assertEqual(digest(d / "out" / "scene.xml"), before)

    def test_recover_refuses_to_write_over_a_spot_lights_texture(self):
        d = self.case("spot")
        (d / "out" / "textures").mkdir(parents=True)
        shutil.copy(self.base / "views" / "cam_a.exr", d / "out" / "textures" / "floor.exr")
        spot = ('  <emitter type="spot"><point name="position" value="0, 1.9, 0"/><rgb name="intensity" value="1"/>'
                '<texture type="bitmap" name="texture"><string name="filename" value="out/textures/floor.exr"/></texture></emitter>\n')
        (d / "scene.xml").write_text(scene_xml(extra=spot))
        before = digest(d / "out" / "textures" / "floor.exr")
        proc = self.run_delight("recover", str(d / "scene.xml"), "--images", str(self.base / "views"), "-o", str(d / "out"),
                                "--force", *FAST)
        self.assert_one_line(proc, 1, "floor.exr", "choose another -o")
        self.assertEqual(digest(d / "out" / "textures" / "floor.exr"), before)

    def test_render_refuses_to_write_over_a_texture_of_the_scene(self):
        d = self.case("render-texture")
        shutil.copy(self.base / "views" / "cam_a.exr", d / "tex.exr")
        (d / "scene.xml").write_text(scene_xml(
            reflectance='<texture type="bitmap" name="reflectance"><string name="filename" value="tex.exr"/></texture>'))
        before = digest(d / "tex.exr")
        proc = self.run_delight("render", str(d / "scene.xml"), "-o", str(d / "tex.exr"), "--spp", "1")
        self.assert_one_line(proc, 1, "tex.exr", "which the scene reads")
        self.assertEqual(digest(d / "tex.exr"), before)
        # The same through a folder: sensor 'tex' would be written to DIR/tex.exr.
        (d / "scene2.xml").write_text(scene_xml(sensors=('id="tex"',),
            reflectance='<texture type="bitmap" name="reflectance"><string name="filename" value="tex.exr"/></texture>'))
        proc = self.run_delight("render", str(d / "scene2.xml"), "-o", str(d), "--spp", "1")
        self.assert_one_line(proc, 1, "which the scene reads")
        self.assertEqual(digest(d / "tex.exr"), before)

    def test_render_refuses_two_sensors_writing_one_file(self):
        # A sensor without an id is named by its index: sensor 0 and a sensor with id="0" both
        # wrote 0.exr; a sensor 'cam_a_variance' and cam_a's --variance file likewise.
        d = self.case("collide")
        for name, sensors, extra in (("index", ("", 'id="0"'), []),
                                     ("variance", ('id="cam_a"', 'id="cam_a_variance"'), ["--variance"])):
            with self.subTest(name=name):
                (d / f"{name}.xml").write_text(scene_xml(sensors=sensors))
                out = d / f"{name}-views"
                proc = self.run_delight("render", str(d / f"{name}.xml"), "-o", str(out), "--spp", "2", *extra)
                self.assert_one_line(proc, 1, "would both be written to")
                self.assertFalse(out.exists(), f"{out} was created")

    def test_a_sensor_named_like_a_variance_file_gets_its_image(self):
        # recover skipped every *_variance image as render --variance's side file, so a sensor
        # with such an id went unused ("has no image").
        d = self.case("variance-id")
        (d / "scene.xml").write_text(scene_xml(sensors=('id="cam_a"', 'id="cam_a_variance"')))
        proc = self.run_delight("render", str(d / "scene.xml"), "-o", str(d / "views"), "--spp", "1", "-q")
        self.assertEqual(proc.returncode, 0, proc.stderr)
        proc = self.run_delight("recover", str(d / "scene.xml"), "--images", str(d / "views"), "-o", str(d / "out"), *FAST)
        self.assertEqual(proc.returncode, 0, proc.stderr)
        self.assertNotIn("has no image", proc.stderr)

    def test_recover_needs_a_light(self):
        d = self.case("dark")
        for name, xml, what in (("none", scene_xml(light=False), "has no emitter"),
                                ("zero", scene_xml(radiance="0"), "dark (zero radiance or intensity)")):
            with self.subTest(name=name):
                (d / f"{name}.xml").write_text(xml)
                out = d / f"{name}-out"
                proc = self.run_delight("recover", str(d / f"{name}.xml"), "--images", str(self.base / "views"), "-o", str(out), *FAST)
                self.assert_one_line(proc, 2, f"{name}.xml", what)
                self.assertFalse(out.exists(), f"{out} was created")

    def test_recover_reads_the_integrators_depth(self):
        # max_depth was ignored: images rendered with max_depth 2 gave albedo 0.17-0.39 for 0.5,
        # silently. 0 and 1 show no reflected light at all: refused, from the scene or --max-depth.
        d = self.case("depth")
        for depth, code in ((1, 2), (0, 2)):
            with self.subTest(depth=depth):
                xml = scene_xml().replace('<scene version="3.0.0">\n', '<scene version="3.0.0">\n  <integrator type="path">'
                                          f'<integer name="max_depth" value="{depth}"/></integrator>\n')
                (d / f"d{depth}.xml").write_text(xml)
                proc = self.run_delight("recover", str(d / f"d{depth}.xml"), "--images", str(self.base / "views"), "-o",
                                        str(d / f"out{depth}"), *FAST)
                self.assert_one_line(proc, code, f"max_depth {depth}")
                self.assertFalse((d / f"out{depth}").exists())
        proc = self.run_delight("recover", str(self.base / "scene.xml"), "--images", str(self.base / "views"), "-o",
                                str(d / "out_opt"), "--max-depth", "1", *FAST)
        self.assert_one_line(proc, 1, "--max-depth 1")

    def test_a_finite_depth_is_modelled(self):
        # A closed room (the light in its ceiling) rendered at max_depth 2 (direct light only) and
        # 3 (one bounce more): recovered with the depth the scene says, the albedo is the true
        # 0.5; read as all bounces (--max-depth -1) it comes out far too low.
        d = self.case("finite_depth")
        walls = "".join(f'''  <shape type="rectangle" id="{name}">
    <transform name="to_world"><scale value="2"/>{t}</transform><ref id="grey"/>
  </shape>
''' for name, t in (("back", '<translate z="-2" y="2"/>'), ("left", '<rotate y="1" angle="90"/><translate x="-2" y="2"/>'),
                     ("right", '<rotate y="1" angle="-90"/><translate x="2" y="2"/>'),
                     ("front", '<rotate y="1" angle="180"/><translate z="2" y="2"/>'),
                     ("top", '<rotate x="1" angle="90"/><translate y="4"/>')))
        results = {}
        for depth in (2, 3):
            xml = scene_xml(extra=walls).replace('<scene version="3.0.0">\n', '<scene version="3.0.0">\n  <integrator type="path">'
                                                 f'<integer name="max_depth" value="{depth}"/></integrator>\n')
            xml = xml.replace('<translate y="2"/></transform>\n    <emitter', '<translate y="3.99"/></transform>\n    <emitter')
            xml = xml.replace('origin="0, 3, 3"', 'origin="0, 3, 1.9"').replace('origin="3, 2.5, -1"', 'origin="1.9, 2.5, -1"')
            (d / f"d{depth}.xml").write_text(xml)
            views = d / f"views{depth}"
            proc = self.run_delight("render", str(d / f"d{depth}.xml"), "-o", str(views), "--spp", "64", "-q")
            self.assertEqual(proc.returncode, 0, proc.stderr)
            for given in ([], ["--max-depth", "-1"]):
                out = d / f"out{depth}{'_all' if given else ''}"
                proc = self.run_delight("recover", str(d / f"d{depth}.xml"), "--images", str(views), "-o", str(out), *FAST, *given)
                self.assertEqual(proc.returncode, 0, proc.stderr)
                proc = self.run_delight("evaluate", str(out), "--truth", str(d / f"d{depth}.xml"), "--no-render", "-q")
                self.assertEqual(proc.returncode, 0, proc.stderr)
                ev = json.loads((out / "evaluation.json").read_text())
                results[(depth, bool(given))] = ev["albedo"]["observed"]["bias"]
        # Measured: modelled +0.2 % (2), +0.4 % (3); as all bounces −25.8 % and −9.8 %.
        for depth in (2, 3):
            self.assertLess(abs(results[(depth, False)]), 0.03, results)
            self.assertLess(results[(depth, True)], -0.08, results)

    def test_a_deeply_nested_report_is_shown_not_a_crash(self):
        # `report` on a report.json edited to nest 50 000 levels overflowed the stack (SIGSEGV).
        d = self.case("deep")
        out = d / "out"
        proc = self.run_delight("recover", str(self.base / "scene.xml"), "--images", str(self.base / "views"), "-o", str(out),
                                *FAST)
        self.assertEqual(proc.returncode, 0, proc.stderr)
        text = (out / "report.json").read_text()
        (out / "report.json").write_text(text.replace('"padding": 4', '"padding": 4, "deep": ' + "[" * 50000 + "]" * 50000, 1))
        self.assertIn('"deep"', (out / "report.json").read_text())
        proc = self.run_delight("report", str(out), "-q")
        self.assertGreaterEqual(proc.returncode, 0, "killed by a signal")
        self.assertIn(proc.returncode, (0, 2), proc.stderr[-500:])

    def test_paths_that_cannot_be_output(self):
        d = self.case("paths")
        os.symlink("loop", d / "loop")  # a link to itself
        scene, views = str(self.base / "scene.xml"), str(self.base / "views")
        for name, args, code, what in (
                ("empty", ["recover", scene, "--images", views, "-o", "", *FAST], 1, "--output"),
                ("empty render", ["render", scene, "-o", "", "--spp", "1"], 1, "--output"),
                ("link loop", ["recover", scene, "--images", views, "-o", str(d / "loop"), *FAST], 3, str(d / "loop")),
                ("link loop images", ["recover", scene, "--images", str(d / "loop"), "-o", str(d / "out"), *FAST], 3,
                 str(d / "loop"))):
            with self.subTest(name=name):
                proc = self.run_delight(*args)
                self.assert_one_line(proc, code, what)
        self.assertFalse((d / "out").exists())

    def test_huge_pixel_values_are_not_radiance(self):
        # 32² views of 1e38 (finite) made NaN maps and black textures, exit 0: such pixels are now
        # left out like NaN ones; views with no usable pixel at all are refused.
        d = self.case("huge")
        shutil.copytree(self.base / "views", d / "views")
        def pfm(path, value):
            with open(path, "wb") as f:
                f.write(b"PF\n24 24\n-1.0\n" + struct.pack("<f", value) * (3 * 24 * 24))
        (d / "views" / "cam_b.exr").unlink()
        pfm(d / "views" / "cam_b.pfm", 1e38)
        proc = self.run_delight("recover", str(self.base / "scene.xml"), "--images", str(d / "views"), "-o", str(d / "out"),
                                *FAST[:-1])
        self.assertEqual(proc.returncode, 0, proc.stderr)
        self.assertIn("576 pixel(s) with NaN, Inf, negative or huge (> 1e+30) values are not used", proc.stderr)
        (d / "views" / "cam_a.exr").unlink()
        pfm(d / "views" / "cam_a.pfm", 1e38)
        proc = self.run_delight("recover", str(self.base / "scene.xml"), "--images", str(d / "views"), "-o", str(d / "out2"),
                                *FAST)
        self.assertEqual(proc.returncode, 2, proc.stderr)  # after each image's warning, the error's one line
        self.assertIn("none of the 2 images has a usable pixel", proc.stderr.strip().splitlines()[-1])
        self.assertFalse((d / "out2").exists())

    def test_a_failed_run_leaves_no_half_written_output(self):
        # A fresh output folder is removed again when the run fails after writing began: on a full
        # disk recover left 21 of its files, render its first views. Here every file may hold at
        # most 3000 bytes (RLIMIT_FSIZE, SIGXFSZ ignored: a larger write fails with EFBIG), so
        # the small meshes are written and the first texture fails.
        import resource
        import signal

        def small_files():
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
            resource.setrlimit(resource.RLIMIT_FSIZE, (3000, 3000))

        d = self.case("half")
        for name, args in (("recover", ["recover", str(self.base / "scene.xml"), "--images", str(self.base / "views"), *FAST]),
                           ("render", ["render", str(self.base / "scene.xml"), "--spp", "1"])):
            with self.subTest(name=name):
                out = d / name
                proc = subprocess.run([self.bin, *args, "-o", str(out)], capture_output=True, text=True, timeout=300,
                                      preexec_fn=small_files)
                self.assert_one_line(proc, 3, "cannot write")
                self.assertFalse(out.exists(), f"{out} was left: {sorted(p.name for p in out.rglob('*'))}")
        # Only what the run created goes: a file someone else put into OUT stays. (The first
        # version of this clean-up removed a new OUT whole: a second run's files, or the user's
        # folder named as OUT/missing/.., went with it.)
        out = d / "shared"
        out.mkdir()
        (out / "keep.txt").write_text("not delight's")
        proc = subprocess.run([self.bin, "recover", str(self.base / "scene.xml"), "--images", str(self.base / "views"), *FAST,
                               "-o", str(out), "--force"], capture_output=True, text=True, timeout=300, preexec_fn=small_files)
        self.assert_one_line(proc, 3, "cannot write")
        self.assertEqual(sorted(p.relative_to(out).as_posix() for p in out.rglob("*")), ["keep.txt"])

    def test_a_failed_force_run_keeps_the_earlier_result(self):
        # `recover --force` overwrote the earlier result file by file: a run that failed or was
        # stopped while writing left a mix of old and new files, described by the old report.json.
        # Now the new files are written into OUT/.delight-writing and moved in once all are there.
        import resource
        import signal

        def small_files():
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
            resource.setrlimit(resource.RLIMIT_FSIZE, (3000, 3000))

        out = self.case("force_fails")
        recover = [self.bin, "recover", str(self.base / "scene.xml"), "--images", str(self.base / "views"), *FAST[2:], "-o", str(out)]
        self.assertEqual(subprocess.run([*recover, "--texture-size", "32"], capture_output=True, text=True, timeout=300).returncode, 0)
        before = {p.relative_to(out).as_posix(): digest(p) for p in out.rglob("*") if p.is_file()}
        self.assertIn("report.json", before)
        # Different options, so that every file would change; the writes fail (files ≤ 3000 bytes).
        proc = subprocess.run([*recover, "--force", "--texture-size", "40"], capture_output=True, text=True, timeout=300,
                              preexec_fn=small_files)
        self.assert_one_line(proc, 3, "cannot write")
        after = {p.relative_to(out).as_posix(): digest(p) for p in out.rglob("*") if p.is_file()}
        self.assertEqual(after, before)
        self.assertFalse((out / ".delight-writing").exists())
        # A folder where a new file must go: refused before anything is replaced.
        (out / "textures" / "floor.png").unlink()
        (out / "textures" / "floor.png").mkdir()
        before = {p.relative_to(out).as_posix(): digest(p) for p in out.rglob("*") if p.is_file()}
        proc = subprocess.run([*recover, "--force", "--texture-size", "40"], capture_output=True, text=True, timeout=300)
        self.assert_one_line(proc, 3, "floor.png", "nothing was replaced")
        self.assertEqual({p.relative_to(out).as_posix(): digest(p) for p in out.rglob("*") if p.is_file()}, before)
        (out / "textures" / "floor.png").rmdir()
        # An evaluation of the earlier textures does not survive their replacement.
        proc = self.run_delight("evaluate", str(out), "--spp", "1", "-q")
        self.assertEqual(proc.returncode, 0, proc.stderr)
        self.assertTrue((out / "evaluation.json").exists())
        proc = subprocess.run([*recover, "--force", "--texture-size", "40"], capture_output=True, text=True, timeout=300)
        self.assertEqual(proc.returncode, 0, proc.stderr)
        self.assertIn("evaluation.json of an earlier evaluate removed", proc.stderr)
        self.assertFalse((out / "evaluation.json").exists())
        self.assertIn("not evaluated", (out / "report.html").read_text())

    def test_textures_too_big_for_memory_are_refused_up_front(self):
        # --texture-size 32768 on two shapes (~430 GB of texture data) ran for minutes, deaf to the
        # first Ctrl-C, on its way to being killed.
        import time
        for cmd, extra in (("recover", ["--texture-size", "32768"]), ("bake", ["--texture-size", "8192", "--max-memory", "1"])):
            with self.subTest(command=cmd):
                out = self.tmp / f"too_big_{cmd}"
                t0 = time.time()
                proc = self.run_delight(cmd, str(self.base / "scene.xml"), "--images", str(self.base / "views"), "-o", str(out), *extra, "-q")
                self.assert_one_line(proc, 3, "need about", "GB", "--texture-size")
                self.assertLess(time.time() - t0, 60)
                self.assertFalse(out.exists())

    def test_an_interrupted_run_leaves_no_empty_folder(self):
        # Ctrl-C kept the files already complete, as it says, but also the empty OUT it had made.
        import signal
        import time
        out = self.case("interrupted") / "new" / "out"
        proc = subprocess.Popen([self.bin, "recover", str(self.base / "scene.xml"), "--images", str(self.base / "views"), "-o",
                                 str(out), "--texture-size", "64", "--solver", "paper", "--photons", "1e9", "-q"],
                                stderr=subprocess.PIPE, text=True)
        deadline = time.time() + 60
        while not out.exists() and time.time() < deadline and proc.poll() is None:
            time.sleep(0.05)
        time.sleep(0.5)  # into the solve
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
        self.assertNotEqual(proc.returncode, 0, err)
        self.assertIn("interrupted", err)
        self.assertFalse(out.exists(), f"{out} was left")
        self.assertFalse(out.parent.exists(), f"{out.parent} was left")

    def test_an_output_path_through_a_missing_folder_is_the_folder_it_names(self):
        # OUT/missing/.. is OUT: the emptiness check read it as absent (its "missing" does not
        # resolve), so a run wrote into a non-empty folder without --force.
        d = self.case("dotdot")
        (d / "mine").mkdir()
        (d / "mine" / "important.txt").write_text("user data")
        proc = self.run_delight("recover", str(self.base / "scene.xml"), "--images", str(self.base / "views"), *FAST,
                                "-o", str(d / "mine" / "missing" / ".."))
        self.assert_one_line(proc, 1, "exists and is not empty; use --force")
        self.assertEqual(sorted(p.name for p in (d / "mine").iterdir()), ["important.txt"])

    def test_more_light_than_the_emitters_give_is_warned(self):
        # Views rendered with the light at 8, recovered with it at 2 (wrong units, or a light the
        # scene seals in): the albedo comes out about 2, is clamped to 1, and a warning says why;
        # with the light as rendered there is no such warning.
        d = self.case("too_bright")
        (d / "scene.xml").write_text(scene_xml())
        proc = self.run_delight("render", str(d / "scene.xml"), "-o", str(d / "views"), "--spp", "16", "-q")
        self.assertEqual(proc.returncode, 0, proc.stderr)
        (d / "dim.xml").write_text(scene_xml(radiance="2"))
        for scene, expect in (("scene.xml", False), ("dim.xml", True)):
            out = d / ("out_" + scene)
            proc = self.run_delight("recover", str(d / scene), "--images", str(d / "views"), "-o", str(out),
                                    "--texture-size", "32", "--gather-samples", "16", "--direct-samples", "16")
            self.assertEqual(proc.returncode, 0, proc.stderr)
            warned = [l for l in proc.stderr.splitlines() if "more light than the scene's emitters" in l]
            self.assertEqual(bool(warned), expect, proc.stderr)
            if expect:  # the box's sides are lit mostly by the floor, whose radiance is the images': not named
                self.assertIn("floor (", warned[0])
            report = json.loads((out / "report.json").read_text())
            far = report["shapes"]["floor"]["albedo_far_above_max"]
            observed = report["shapes"]["floor"]["observed"]
            if expect:
                self.assertGreater(far, observed // 2)
            else:
                self.assertLess(far, max(1, observed // 100))

    def test_one_run_at_a_time_writes_into_an_output_folder(self):
        # Two `recover --force` runs into one OUT mixed their files. A run holds a lock on OUT
        # (flock) while it writes; here this test holds it, as another run would.
        import fcntl
        out = self.case("locked")
        (out / "keep.txt").write_text("another run's")
        fd = os.open(out, os.O_RDONLY)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            for cmd in (["recover", str(self.base / "scene.xml"), "--images", str(self.base / "views"), *FAST, "-o", str(out),
                         "--force"], ["evaluate", str(out), "--spp", "1", "-q"]):
                with self.subTest(command=cmd[0]):
                    proc = self.run_delight(*cmd)
                    self.assert_one_line(proc, 1, "in use by another delight run")
                    self.assertEqual(sorted(p.name for p in out.iterdir()), ["keep.txt"])
        finally:
            os.close(fd)
        # Released (the other run ended): it goes on.
        proc = self.run_delight("recover", str(self.base / "scene.xml"), "--images", str(self.base / "views"), *FAST, "-o",
                                str(out), "--force")
        self.assertEqual(proc.returncode, 0, proc.stderr)

if __name__ == "__main__":
    if not os.environ.get("DELIGHT_BIN") or not os.path.exists(os.environ["DELIGHT_BIN"]):
        print("DELIGHT_BIN not set or missing: skipped")
        sys.exit(77)
    result = unittest.main(exit=False).result
    sys.exit(0 if result.wasSuccessful() else 1)
