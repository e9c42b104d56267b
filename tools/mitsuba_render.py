#!/usr/bin/env python3
"""Renders every sensor of a Mitsuba 3 scene with Mitsuba 3 to OUT/<sensor id or index>.exr.

    tools/mitsuba_render.py SCENE.xml -o OUT [--spp N] [--seed S] [--variant V]
                            [-D name=value]... [--sensor ID|INDEX]... [--png]

Sensors without an id are named by their 0-based index among the scene's sensors (as `delight
render` names them). -D overrides a <default> (mi.load_file(path, name=value)). --spp overrides
the sensor's sample count. --png also writes an sRGB preview beside each EXR.
Default variant scalar_rgb: llvm_ad_rgb aborts inside Debian 12's libLLVM 15.
"""
import argparse
import re
import sys
import time
from pathlib import Path


def sensor_name(sensor, index: int) -> str:
    sid = sensor.id()
    # Mitsuba names objects without an id itself (e.g. "_unnamed_3"), or leaves the id empty.
    if not sid or sid.startswith("_unnamed"):
        return str(index)
    return sid


def parse_defines(items):
    out = {}
    for item in items or []:
        if "=" not in item:
            raise SystemExit(f"mitsuba_render: -D expects name=value, got {item!r}")
        k, v = item.split("=", 1)
        if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", k):
            raise SystemExit(f"mitsuba_render: bad parameter name {k!r}")
        out[k] = v
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scene")
    ap.add_argument("-o", "--out", required=True, help="output folder")
    ap.add_argument("--spp", type=int, help="samples per pixel (default: the sensor's)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--variant", default="scalar_rgb")
    ap.add_argument("-D", dest="defines", action="append", metavar="NAME=VALUE")
    ap.add_argument("--sensor", action="append", help="render only these sensors (id or index)")
    ap.add_argument("--png", action="store_true", help="also write an sRGB PNG preview")
    args = ap.parse_args(argv)

    import mitsuba as mi
    mi.set_variant(args.variant)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    try:
        scene = mi.load_file(args.scene, **parse_defines(args.defines))
    except Exception as e:  # Mitsuba reports scene errors as exceptions with a long message
        print(f"mitsuba_render: {args.scene}: {str(e).strip().splitlines()[-1]}", file=sys.stderr)
        return 2
    sensors = scene.sensors()
    names = [sensor_name(s, i) for i, s in enumerate(sensors)]
    wanted = set(args.sensor or [])
    unknown = wanted - set(names) - {str(i) for i in range(len(sensors))}
    if unknown:
        print(f"mitsuba_render: no sensor {sorted(unknown)}; the scene has {names}", file=sys.stderr)
        return 1
    for i, (sensor, name) in enumerate(zip(sensors, names)):
        if wanted and name not in wanted and str(i) not in wanted:
            continue
        t = time.time()
        img = mi.render(scene, sensor=i, spp=args.spp or 0, seed=args.seed)
        bmp = mi.Bitmap(img)
        path = out / f"{name}.exr"
        bmp.write(str(path))
        if args.png:
            bmp.convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.UInt8, True).write(
                str(path.with_suffix(".png")))
        spp = args.spp or sensor.sampler().sample_count()
        print(f"{path}  {bmp.width()}x{bmp.height()}  {spp} spp  {time.time() - t:.1f} s",
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
