"""Ctrl-C during `delight recover`: exit code 130, one line saying so, no temporary file left,
no report.json (the job did not finish), and every file that is there is complete. Also the
progress bars: drawn (forced with DELIGHT_PROGRESS=1) with a rate and the time left, and absent
when stderr is not a terminal."""
import os
import signal
import subprocess
import tempfile
import time
import unittest
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "datasets" / "cbox"
VIEWS = ["view_front", "view_top", "view_front_left"]


def job(out, extra_env=None):
    env = dict(os.environ)
    env.update(extra_env or {})
    args = [os.environ["DELIGHT_BIN"], "recover", str(DATA / "scene.xml"), "--images", str(Path(out).parent / "none"),
            "-o", str(out), "--threads", "2"]
    for v in VIEWS:
        args += ["--image", f"{v}={DATA / 'views' / (v + '.exr')}"]
    (Path(out).parent / "none").mkdir(exist_ok=True)
    return subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


class Interrupt(unittest.TestCase):
    def setUp(self):
        if not (DATA / "scene.xml").exists():
            raise unittest.SkipTest("datasets/cbox missing")

    def test_ctrl_c_leaves_only_complete_files(self):
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / "out"
            p = job(out, {"DELIGHT_PROGRESS": "1"})
            # Wait until E_d runs (the bar says so), then interrupt.
            deadline = time.time() + 120
            seen = ""
            while time.time() < deadline and "E_d" not in seen:
                chunk = p.stderr.read(64)
                if not chunk:
                    break
                seen += chunk
            self.assertIn("E_d", seen, "no progress bar for E_d was drawn")
            p.send_signal(signal.SIGINT)
            _, err = p.communicate(timeout=120)
            err = seen + err
            self.assertEqual(p.returncode, 130, err[-2000:])
            self.assertIn("interrupted", err)
            self.assertRegex(err, r"rows/s", "the bar shows a rate")
            self.assertRegex(err, r"\d+s left", "the bar shows the time left")
            leftovers = [f for f in out.rglob("*") if f.name.startswith(".tmp")]
            self.assertEqual(leftovers, [], "temporary files left behind")
            self.assertFalse((out / "report.json").exists(), "report.json means a finished job")
            # Whatever is there is complete: every OBJ ends with its last face.
            for obj in (out / "meshes").glob("*.obj"):
                self.assertTrue(obj.read_text().rstrip().splitlines()[-1].startswith("f "), obj)

    def test_ctrl_c_during_the_atlas_stops_at_once(self):
        # xatlas's charts and packing of a big mesh (here 180k triangles at 2048²: ~7 s of charts,
        # then packs of ~0.8 s each) ran on after the first Ctrl-C until they were done (5.5 s
        # measured); xatlas is now asked to cancel (its progress callback), so recover stops at once.
        import math
        with tempfile.TemporaryDirectory() as tmp:
            d = Path(tmp)
            n = 300
            with open(d / "grid.obj", "w") as f:
                for j in range(n + 1):
                    for i in range(n + 1):
                        x, z = i / n * 2 - 1, j / n * 2 - 1
                        f.write(f"v {x:.5f} {0.05 * math.sin(9 * x) * math.cos(7 * z):.5f} {z:.5f}\n")
                for j in range(n):
                    for i in range(n):
                        a = j * (n + 1) + i + 1
                        f.write(f"f {a} {a + n + 1} {a + 1}\nf {a + 1} {a + n + 1} {a + n + 2}\n")
            (d / "scene.xml").write_text("""<scene version="3.0.0">
<sensor type="perspective"><float name="fov" value="45"/>
<transform name="to_world"><lookat origin="0,3,3" target="0,0,0" up="0,1,0"/></transform>
<film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="32"/></film></sensor>
<shape type="obj"><string name="filename" value="grid.obj"/><bsdf type="diffuse"/></shape>
<emitter type="point"><point name="position" x="0" y="3" z="0"/><rgb name="intensity" value="10"/></emitter>
</scene>""")
            r = subprocess.run([os.environ["DELIGHT_BIN"], "render", str(d / "scene.xml"), "-o", str(d / "views"), "--spp", "1", "-q"],
                               capture_output=True, text=True, timeout=300)
            self.assertEqual(r.returncode, 0, r.stderr)
            p = subprocess.Popen([os.environ["DELIGHT_BIN"], "recover", str(d / "scene.xml"), "--images", str(d / "views"),
                                  "-o", str(d / "out"), "--texture-size", "2048", "-v"],
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            seen = ""
            while "Embree" not in seen:  # the scene is loaded and its BVH built: the atlas is next
                line = p.stderr.readline()
                if not line:
                    break
                seen += line
            self.assertIn("Embree", seen)
            time.sleep(1.5)  # within the charts (~7 s here; more on a slower machine)
            sent = time.time()
            p.send_signal(signal.SIGINT)
            _, err = p.communicate(timeout=300)
            waited = time.time() - sent
            self.assertEqual(p.returncode, 130, (seen + err)[-2000:])
            self.assertLess(waited, 3.0, f"recover took {waited:.1f} s to stop after Ctrl-C")

    def test_no_bars_when_not_a_terminal(self):
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / "out"
            os.environ.pop("DELIGHT_PROGRESS", None)
            p = job(out)
            time.sleep(3)
            p.send_signal(signal.SIGINT)
            _, err = p.communicate(timeout=120)
            self.assertNotIn("\r", err)
            self.assertNotRegex(err, r"\d+s left")


if __name__ == "__main__":
    unittest.main()
