#!/usr/bin/env python3
"""Compares an image with a reference: bias of the mean, RMSE and, given variances, the fraction
of pixel-channels beyond 5 (and 3) sigma — the conformance tests' metrics (tests/conformance).

    tools/compare_images.py IMAGE.exr REF.exr [--variance IMAGE_variance.exr]
                            [--ref-variance REF_variance.exr] [--floor-abs A] [--floor-rel R]
                            [--json]

Exit 0 when |bias| <= 0.5 % and (with a variance) <= 0.5 % beyond 5 sigma, 1 otherwise,
2 on bad input.
"""
import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests" / "conformance"))
import conformance as C  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("image")
    ap.add_argument("ref")
    ap.add_argument("--variance", help="variance of the image's pixel means (delight --variance)")
    ap.add_argument("--ref-variance", help="variance of the reference's pixel means")
    ap.add_argument("--floor-abs", type=float, default=0.0, help="absolute sigma floor")
    ap.add_argument("--floor-rel", type=float, default=0.0, help="sigma floor relative to ref")
    ap.add_argument("--json", action="store_true", help="print the metrics as JSON")
    args = ap.parse_args(argv)
    try:
        img = C.read_exr(args.image)
        ref = C.read_exr(args.ref)
        var = C.read_exr(args.variance) if args.variance else None
        var_ref = C.read_exr(args.ref_variance) if args.ref_variance else None
        m = C.compare(img, ref, var, var_ref, args.floor_abs, args.floor_rel)
    except Exception as e:
        print(f"compare_images: {e}", file=sys.stderr)
        return 2
    ok = abs(m["bias"]) <= C.BIAS_LIMIT and (m["outliers"] is None
                                             or m["outliers"] <= C.OUTLIER_LIMIT)
    if args.json:
        print(json.dumps({**m, "passed": ok}))
    else:
        print(f"mean {m['mean']:.6g}  ref mean {m['ref_mean']:.6g}  bias {100 * m['bias']:+.3f} %  "
              f"rmse {m['rmse']:.4g}")
        if m["outliers"] is not None:
            print(f"beyond 5 sigma {100 * m['outliers']:.3f} %  "
                  f"beyond 3 sigma {100 * m['outliers_3sigma']:.3f} % (0.27 % expected)")
        print("ok" if ok else "FAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
