"""Every scene in tests/data/bad/ must fail `delight info` with exit code 2 and exactly one line
on stderr, "FILE:LINE:COL: message" (FILE being the file that holds the mistake); out-of-range
recover options fail with one line and write nothing."""
import os
import re
import subprocess
import sys
import unittest
from pathlib import Path

BAD_DIR = Path(__file__).resolve().parent.parent / "data" / "bad"
# Mistakes inside an included file (or a spectrum file) are reported in that file.
REPORTED_FILE = {"include_error.xml": BAD_DIR / "fragments" / "bad_fragment.xml",
                 "include_not_scene.xml": BAD_DIR / "fragments" / "shape_root.xml",
                 "spectrum_file_bad.xml": BAD_DIR / "spectrum_file_bad.spd"}  # the bad line is in the spectrum file
LINE_RE = re.compile(r"^(?P<file>.+?):(?P<line>\d+):(?P<col>\d+): \S")


class BadInputs(unittest.TestCase):
    def test_bad_scenes(self):
        files = sorted(BAD_DIR.glob("*.xml"))
        self.assertTrue(files, f"no bad scenes in {BAD_DIR}")
        for scene in files:
            with self.subTest(scene=scene.name):
                proc = subprocess.run([os.environ["DELIGHT_BIN"], "info", str(scene)],
                                      capture_output=True, text=True, timeout=120)
                self.assertEqual(proc.returncode, 2, f"exit code; stderr: {proc.stderr!r}")
                lines = proc.stderr.splitlines()
                self.assertEqual(len(lines), 1, f"expected one line on stderr, got {lines!r}")
                m = LINE_RE.match(lines[0])
                self.assertIsNotNone(m, f"not 'FILE:LINE:COL: message': {lines[0]!r}")
                expected = REPORTED_FILE.get(scene.name, scene)
                self.assertEqual(Path(m["file"]).resolve(), expected.resolve(), lines[0])
                self.assertGreater(int(m["line"]), 0, lines[0])
                self.assertGreater(int(m["col"]), 0, lines[0])

    def test_unused_define(self):
        # A -D the scene never reads (a typo of a <default>'s name) was ignored silently; Mitsuba
        # refuses it too. One line naming it, exit 1, nothing written.
        root = Path(__file__).resolve().parent.parent.parent
        scene = root / "datasets" / "cbox" / "scene.xml"
        out = Path(os.environ.get("TMPDIR", "/tmp")) / f"delight-unused-define-{os.getpid()}"
        for cmd in (["info", str(scene)], ["recover", str(scene), "--images", str(scene.parent / "views"), "-o", str(out)]):
            with self.subTest(command=cmd[0]):
                proc = subprocess.run([os.environ["DELIGHT_BIN"], *cmd, "-D", "no_such_param=3"],
                                      capture_output=True, text=True, timeout=120)
                self.assertEqual(proc.returncode, 1, proc.stderr)
                lines = proc.stderr.splitlines()
                self.assertEqual(len(lines), 1, f"expected one line on stderr, got {lines!r}")
                self.assertIn("-D no_such_param=3", lines[0])
                self.assertIn(str(scene), lines[0])
                self.assertFalse(out.exists(), f"{out} was created")
        # report reads no scene, evaluate only --truth's: -D was accepted there and did nothing.
        for cmd, needle in ((["report", str(out)], "report reads no scene"), (["evaluate", str(out)], "--truth")):
            with self.subTest(command=cmd[0]):
                proc = subprocess.run([os.environ["DELIGHT_BIN"], *cmd, "-D", "res=0"], capture_output=True, text=True, timeout=120)
                self.assertEqual(proc.returncode, 1, proc.stderr)
                lines = proc.stderr.splitlines()
                self.assertEqual(len(lines), 1, f"expected one line on stderr, got {lines!r}")
                self.assertIn("-D res=0", lines[0])
                self.assertIn(needle, lines[0])

    def test_bad_solver_options(self):
        # Out-of-range recover options: one line naming the option, a non-zero exit code, and
        # nothing written (the check comes before the inputs are read or the output made).
        root = Path(__file__).resolve().parent.parent.parent
        scene = root / "datasets" / "cbox" / "scene.xml"
        for option, value in (("--albedo-max", "0"), ("--albedo-max", "-1"), ("--albedo-max", "nan"),
                              ("--indirect-smoothing", "-2"), ("--noise-budget", "-1"), ("--gather-samples", "0"),
                              ("--direct-samples", "-5"), ("--iterations", "0"), ("--photons", "0"),
                              ("--photons", "-1"), ("--texture-size", "-3"), ("--texture-size", "4"),
                              ("--alpha", "-1"), ("--padding", "-1"), ("--threads", "-4"), ("--threads", "5000"), ("--tolerance", "-1"),
                              ("--seed", "-1"), ("--seed", "99999999999999999999999"), ("--median-filter", "100000"),
                              ("--texture-size", "abc"), ("--texture-range", "16:32abc"), ("--texture-range", "16:1e3"),
                              ("--noise-budget", "inf"), ("--tolerance", "inf"), ("--alpha", "inf"), ("--max-chart-area", "inf")):
            with self.subTest(option=option, value=value):
                out = Path(os.environ.get("TMPDIR", "/tmp")) / f"delight-bad-option-{os.getpid()}"
                proc = subprocess.run([os.environ["DELIGHT_BIN"], "recover", str(scene), "--images",
                                       str(scene.parent / "views"), "-o", str(out), f"{option}={value}"],
                                      capture_output=True, text=True, timeout=120)
                self.assertNotEqual(proc.returncode, 0, proc.stderr)
                lines = proc.stderr.splitlines()
                self.assertEqual(len(lines), 1, f"expected one line on stderr, got {lines!r}")
                self.assertIn(option, lines[0])
                self.assertFalse(out.exists(), f"{out} was created")

    def test_bad_render_spp(self):
        root = Path(__file__).resolve().parent.parent.parent
        out = Path(os.environ.get("TMPDIR", "/tmp")) / f"delight-bad-spp-{os.getpid()}.exr"
        for value in ("0", "-3"):
            with self.subTest(value=value):
                proc = subprocess.run([os.environ["DELIGHT_BIN"], "render", str(root / "datasets" / "cbox" / "scene.xml"),
                                       "-o", str(out), "--spp", value], capture_output=True, text=True, timeout=120)
                self.assertNotEqual(proc.returncode, 0, proc.stderr)
                lines = proc.stderr.splitlines()
                self.assertEqual(len(lines), 1, f"expected one line on stderr, got {lines!r}")
                self.assertIn("--spp", lines[0])
                self.assertFalse(out.exists(), f"{out} was created")

    def test_render_huge_film(self):
        # A 100000x100000 film (valid XML, up to 2^20 a side) asked render for 2 x 112 GiB: it
        # failed with 'out of memory (try a smaller --texture-size ...)', exit 4, after creating
        # the output folder. Now one line at the sensor, exit 2, before anything is written.
        tmp = Path(os.environ.get("TMPDIR", "/tmp"))
        scene = tmp / f"delight-huge-film-{os.getpid()}.xml"
        scene.write_text('<scene version="3.0.0">\n'
                         '  <sensor type="perspective" id="small"><film type="hdrfilm"><integer name="width" value="8"/>'
                         '<integer name="height" value="8"/></film></sensor>\n'
                         '  <sensor type="perspective" id="huge"><film type="hdrfilm"><integer name="width" value="100000"/>'
                         '<integer name="height" value="100000"/></film></sensor>\n'
                         '  <shape type="sphere"/>\n'
                         '</scene>\n')
        try:
            for out in (tmp / f"delight-huge-film-{os.getpid()}", tmp / f"delight-huge-film-{os.getpid()}.exr"):
                with self.subTest(out=out.name):
                    args = ["--sensor", "huge"] if out.suffix else []
                    proc = subprocess.run([os.environ["DELIGHT_BIN"], "render", str(scene), "-o", str(out), "--spp", "1",
                                           *args], capture_output=True, text=True, timeout=120)
                    self.assertEqual(proc.returncode, 2, proc.stderr)
                    lines = proc.stderr.splitlines()
                    self.assertEqual(len(lines), 1, f"expected one line on stderr, got {lines!r}")
                    self.assertTrue(lines[0].startswith(f"{scene}:3:3: "), lines[0])
                    self.assertIn("100000×100000", lines[0])
                    self.assertFalse(out.exists(), f"{out} was created")
        finally:
            scene.unlink()


if __name__ == "__main__":
    if not os.environ.get("DELIGHT_BIN") or not os.path.exists(os.environ["DELIGHT_BIN"]):
        print("DELIGHT_BIN not set or missing: skipped")
        sys.exit(77)
    result = unittest.main(exit=False).result
    sys.exit(0 if result.wasSuccessful() else 1)
