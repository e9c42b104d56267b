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
