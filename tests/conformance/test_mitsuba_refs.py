"""delight against the reference images that ship with Mitsuba 3's own tests.

Each scene is rendered by delight at a few seconds' worth of samples and compared with Mitsuba's
reference EXR (see conformance.py for the metrics). The scene files are used as they lie in the
shared data: their transcriptions were checked against the references with Mitsuba 3.9.1 itself
(scalar_rgb, 16 seeds x 256 spp; all four within |bias| 0.02 %, > 5 sigma <= 0.06 %).

CONFORMANCE_RENDERER=mitsuba runs the same checks with Mitsuba in delight's place (variance from
16 seeds): a check of the scenes, references and thresholds that needs no delight binary.
"""
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import conformance as C  # noqa: E402

INTEGRATORS = "tests/integrators"
SCENES = "tests/scenes"


class Case:
    def __init__(self, name, scene, ref, spp, ref_spp=None, floor_abs=0.0, floor_rel=0.0):
        self.name = name
        self.scene = scene          # relative to the Mitsuba data root
        self.ref = ref
        self.spp = spp
        # Samples behind the reference: its variance of the mean is estimated as Mitsuba's
        # per-sample variance (measured here, cached) / ref_spp.
        self.ref_spp = ref_spp
        self.floor_abs = floor_abs
        self.floor_rel = floor_rel


CASES = [
    # Mitsuba's test_ad_integrators.py references: path, max_depth 2, box filter, 128², 12000 spp.
    *[Case(n, f"{INTEGRATORS}/scenes/{n}.xml", f"{INTEGRATORS}/test_{n}_image_primal_ref.exr",
           spp=1024, ref_spp=12000)
      for n in ("area_light_radiance", "diffuse_albedo", "point_light_intensity",
                "translate_diffuse_rectangle_constant")],
    # Textured rectangles, point light, direct integrator, gaussian filter; the reference was made
    # by Mitsuba 2.1 with an unknown sample count. Against Mitsuba 3 at 4096 spp it shows an
    # absolute noise of ~1.7e-4 RMS (0.1 % of the values) even where the per-sample variance is
    # ~0 (flat texture under a point light): a floor of 1e-4 + 0.1 % keeps Mitsuba 3 itself at
    # 0.000 % beyond 5 sigma, 0.25 % beyond 3 sigma (0.27 % expected).
    Case("texture_interp_direct", f"{SCENES}/texture_interp/test_texture_interp_direct.xml",
         f"{SCENES}/texture_interp/refs/test_texture_interp_ref_rgb.exr",
         spp=1024, floor_abs=1e-4, floor_rel=1e-3),
    # Textured spot light on a rectangle, direct integrator, box filter, 48². Reference from
    # Mitsuba 2.0, sample count unknown: against Mitsuba 3 its noise is that of ~5000-20000 spp
    # (5000 taken; with it Mitsuba 3 at 4096 spp: 0.000 % beyond 5 sigma, 0.16 % beyond 3).
    Case("spot_direct", f"{SCENES}/spot_light/test_spot_direct.xml",
         f"{SCENES}/spot_light/refs/test_spot_ref_rgb.exr", spp=4096, ref_spp=5000),
]


def render(case: Case):
    scene = C.mitsuba_data() / case.scene
    if os.environ.get("CONFORMANCE_RENDERER") == "mitsuba":
        return C.mitsuba_render(scene, spp=case.spp, seeds=16)
    return C.render_delight(scene, case.name, case.spp)


class MitsubaReferences(C.ConformanceCase):
    pass


def _make_test(case: Case):
    def test(self):
        ref = C.read_exr(C.mitsuba_data() / case.ref)
        img, var, seconds = render(case)
        var_ref = None
        if case.ref_spp is not None:
            ps = C.mitsuba_sample_variance(C.mitsuba_data() / case.scene, case.name)
            var_ref = ps / case.ref_spp
        m = C.compare(img, ref, var, var_ref, case.floor_abs, case.floor_rel)
        row = C.record(case.name, case.spp, m, seconds, test="mitsuba_refs",
                       renderer=os.environ.get("CONFORMANCE_RENDERER", "delight"))
        self.check_row(row)
    return test


for _c in CASES:
    setattr(MitsubaReferences, f"test_{_c.name}", _make_test(_c))


if __name__ == "__main__":
    if os.environ.get("CONFORMANCE_RENDERER") == "mitsuba":
        os.environ.setdefault("DELIGHT_BIN", sys.executable)  # no delight needed
    C.main()
