"""A directional light (Mitsuba's `directional`, light along `direction` with an `irradiance`) on
Mitsuba's renders: a floor and a sphere under a low sun, three views rendered by Mitsuba 3.
delight's own render of the scene agrees with Mitsuba's, and `recover` gives back the albedo.

Measured (96² views, 512 spp, 64² textures): render means within 0.014 % of Mitsuba's, 8×8 block
means within 0.07 %; recovered albedo bias floor +0.5 %, sphere +0.1 %. The test takes ~15 s.
"""
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import conformance as C  # noqa: E402

RES = 96
SPP = 512
SENSORS = [("s0", "4, 3, 2"), ("s1", "-3, 3.5, 3"), ("s2", "0.5, 3, -4")]


def write_scene(d: Path):
    sensors = "".join(f"""  <sensor type="perspective" id="{name}"><float name="fov" value="40"/>
    <transform name="to_world"><lookat origin="{origin}" target="0, 0.3, 0" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="{SPP}"/></sampler>
    <film type="hdrfilm"><integer name="width" value="{RES}"/><integer name="height" value="{RES}"/><rfilter type="box"/></film>
  </sensor>
""" for name, origin in SENSORS)
    (d / "scene.xml").write_text(f"""<scene version="3.0.0">
  <integrator type="path"/>
{sensors}  <shape type="rectangle" id="floor">
    <transform name="to_world"><rotate x="1" angle="-90"/><scale value="2"/></transform>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf>
  </shape>
  <shape type="sphere" id="ball"><point name="center" x="0" y="0.8" z="0"/><float name="radius" value="0.5"/>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.3, 0.5, 0.7"/></bsdf>
  </shape>
  <emitter type="directional" id="sun"><vector name="direction" x="0.4" y="-1" z="0.25"/>
    <rgb name="irradiance" value="3, 2.8, 2.5"/></emitter>
</scene>
""")


def run(cmd):
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    if proc.returncode != 0:
        raise C.DelightError(f"{' '.join(cmd)}: exit {proc.returncode}: {proc.stderr.strip()}")


class Directional(C.ConformanceCase):
    def test_directional_light_renders_and_recovers_as_in_mitsuba(self):
        d = C.work_dir("directional")
        write_scene(d)
        C.mitsuba_views(d / "scene.xml", d / "views", [name for name, _ in SENSORS])
        run([str(C.delight_bin()), "render", str(d / "scene.xml"), "-o", str(d / "mine"), "-q"])
        for name, _ in SENSORS:
            ref, img = C.read_exr(d / "views" / f"{name}.exr")[..., :3], C.read_exr(d / "mine" / f"{name}.exr")[..., :3]
            blocks = lambda a: a.reshape(RES // 8, 8, RES // 8, 8, 3).mean(axis=(1, 3))
            ratio = img.mean() / ref.mean() - 1
            block = np.abs(blocks(img) - blocks(ref)).mean() / ref.mean()
            print(f"{name}: delight / Mitsuba mean {100 * ratio:+.4f} %, 8x8 blocks {100 * block:.3f} %")
            self.assertLess(abs(ratio), 0.003, name)
            self.assertLess(block, 0.01, name)
        bias = C.recover_albedo_bias(d / "scene.xml", d / "views", d / "out", ["--texture-size", "64"])
        print(f"albedo bias: floor {100 * bias['floor']:+.2f} %, ball {100 * bias['ball']:+.2f} %")
        self.assertLess(abs(bias["floor"]), 0.02)
        self.assertLess(abs(bias["ball"]), 0.03)


if __name__ == "__main__":
    os.environ.setdefault("DELIGHT_WORK", "/tmp/delight-conformance")
    C.main()
