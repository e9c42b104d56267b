"""What no camera saw, on Mitsuba's renders: a coarse smooth sphere (80 triangles, vertex normals)
resting on a floor, lit by a square light, seen by four cameras from above, rendered by Mitsuba 3.
No camera sees the sphere's underside, which lights the floor around its foot. `delight recover`
with the gather solver's second pass (the default) models that radiance as rho/pi (E_d + E_i);
with `--one-pass` it is inpainted from the sphere's lit sides and the floor comes out too dark.

Measured (96² views, 256 spp, automatic texture sizes): floor albedo bias -9.1 % in one pass,
+1.0 % with the second; the sphere's -2.5 % / +0.1 %. The whole test takes ~10 s.
"""
import math
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import conformance as C  # noqa: E402

RES = 96
SPP = 256


def write_scene(d: Path):
    """The UV sphere (8 × 6 segments: its normals are the sphere's), the floor, the light, the views."""
    nu, nv = 8, 6
    verts, faces = [], []
    for j in range(nv + 1):
        th = math.pi * j / nv
        for i in range(nu):
            ph = 2 * math.pi * i / nu
            verts.append((math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph), math.cos(th)))
    for j in range(nv):
        for i in range(nu):
            a, b = j * nu + i, j * nu + (i + 1) % nu
            if j > 0:
                faces.append((a, a + nu, b))
            if j < nv - 1:
                faces.append((b, a + nu, b + nu))
    with open(d / "sphere.obj", "w") as f:
        for v in verts:
            f.write("v %.6f %.6f %.6f\n" % v)
        for v in verts:
            f.write("vn %.6f %.6f %.6f\n" % v)
        for t in faces:
            f.write("f " + " ".join(f"{k + 1}//{k + 1}" for k in t) + "\n")
    sensors = ""
    for k in range(4):
        ph = 2 * math.pi * (k + 0.5) / 4
        o = (4 * math.cos(ph), 4 * math.sin(ph), 2.5)
        sensors += f"""  <sensor type="perspective" id="view{k}"><float name="fov" value="35"/>
    <transform name="to_world"><lookat origin="{o[0]:.4f},{o[1]:.4f},{o[2]:.4f}" target="0,0,0.2" up="0,0,1"/></transform>
    <sampler type="independent"><integer name="sample_count" value="{SPP}"/></sampler>
    <film type="hdrfilm"><integer name="width" value="{RES}"/><integer name="height" value="{RES}"/><rfilter type="box"/></film>
  </sensor>
"""
    xml = f"""<scene version="3.0.0">
  <integrator type="path"/>
{sensors}  <bsdf type="diffuse" id="grey"><rgb name="reflectance" value="0.5"/></bsdf>
  <shape type="obj" id="sphere"><string name="filename" value="sphere.obj"/><ref id="grey"/></shape>
  <shape type="rectangle" id="floor"><transform name="to_world"><scale value="3"/><translate z="-1"/></transform><ref id="grey"/></shape>
  <shape type="rectangle" id="light">
    <transform name="to_world"><scale value="0.6"/><rotate x="1" angle="180"/><translate x="1.2" y="0.5" z="3"/></transform>
    <emitter type="area"><rgb name="radiance" value="12"/></emitter>
  </shape>
</scene>
"""
    (d / "scene.xml").write_text(xml)


def recover_bias(d: Path, name: str, extra):
    """recover + evaluate; returns {shape: ratio bias of the observed texels' albedo}."""
    return C.recover_albedo_bias(d / "scene.xml", d / "views", d / name, extra)


class Unseen(C.ConformanceCase):
    def test_floor_next_to_an_unseen_underside(self):
        d = C.work_dir("unseen")
        write_scene(d)
        C.mitsuba_views(d / "scene.xml", d / "views", [f"view{k}" for k in range(4)])
        two = recover_bias(d, "two-passes", [])
        one = recover_bias(d, "one-pass", ["--one-pass"])
        print(f"floor albedo bias: one pass {100 * one['floor']:+.2f} %, two passes {100 * two['floor']:+.2f} %; "
              f"sphere {100 * one['sphere']:+.2f} % / {100 * two['sphere']:+.2f} %")
        self.assertLess(one["floor"], -0.05, "one pass: the inpainted underside no longer darkens the floor?")
        self.assertLess(abs(two["floor"]), 0.02)
        self.assertLess(abs(two["sphere"]), 0.02)


if __name__ == "__main__":
    os.environ.setdefault("DELIGHT_WORK", "/tmp/delight-conformance")
    C.main()
