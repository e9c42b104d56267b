"""delight against Mitsuba 3 on Mitsuba's Cornell box (cbox-rgb.xml), both rendered here with the
same resolution, samples and path depth. Mitsuba's variance of the mean comes from 16 seeds; it
is added to delight's, so the 5 sigma test accounts for the noise of both images.

Mitsuba runs in scalar_rgb: llvm_ad_rgb aborts inside Debian 12's libLLVM 15 (see conformance.py).
At 128², 512 spp, max_depth 6 Mitsuba takes ~12 s on 2 cores.
"""
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import conformance as C  # noqa: E402

RES = 128
SPP = 512
MAX_DEPTH = 6


class CornellBox(C.ConformanceCase):
    def test_cbox_rgb(self):
        scene = C.mitsuba_data() / "cbox" / "cbox-rgb.xml"
        params = {"res": RES, "spp": SPP, "max_depth": MAX_DEPTH}
        ref, var_ref, t_ref = C.mitsuba_render(scene, spp=SPP, seeds=16, params=params)
        C.write_exr(C.work_dir() / "cbox_rgb_mitsuba.exr", ref)
        if os.environ.get("CONFORMANCE_RENDERER") == "mitsuba":
            img, var, seconds = C.mitsuba_render(scene, spp=SPP, seeds=16, seed0=5000, params=params)
        else:
            img, var, seconds = C.render_delight(scene, "cbox_rgb", SPP, max_depth=MAX_DEPTH,
                                                 defines={k: str(v) for k, v in params.items()})
        m = C.compare(img, ref, var, var_ref)
        row = C.record(f"cbox-rgb ({RES}², depth {MAX_DEPTH})", SPP, m, seconds, test="cbox",
                       mitsuba_seconds=t_ref,
                       renderer=os.environ.get("CONFORMANCE_RENDERER", "delight"))
        self.check_row(row)


if __name__ == "__main__":
    if os.environ.get("CONFORMANCE_RENDERER") == "mitsuba":
        os.environ.setdefault("DELIGHT_BIN", sys.executable)
    C.main()
