#!/usr/bin/env python3
"""Writes the Cornell box example: meshes/*.obj and scene.xml (standard library only).

Geometry: the published measurements of the Cornell box (Cornell University Program of Computer
Graphics, "Cornell Box Data"), in its units (about millimetres): x from the green wall (x = 0)
to the red wall (x ~ 556), y up from the floor to the ceiling (548.8), z from the open front
(z = 0) to the back wall (559.2). The light is the measured 130 x 105 opening
(x 213..343, z 227..332), here a quad 0.5 below the ceiling, facing down.

Every quad has its own four vertices and faces are listed so that Mitsuba's triangle normal
cross(p1 - p0, p2 - p0) points into the room (walls) or out of the block (boxes); the script
checks this. Run it again after changing anything here: `python3 make_scene.py`.
"""
import math
from pathlib import Path

HERE = Path(__file__).resolve().parent
CENTER = (278.0, 274.4, 279.6)

# name: (quads, reflectance, kind); kind "room" faces inward, "block" faces outward
QUADS = {
    "floor": ([[(552.8, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 559.2), (549.6, 0.0, 559.2)]],
              "white", "room"),
    "ceiling": ([[(556.0, 548.8, 0.0), (556.0, 548.8, 559.2), (0.0, 548.8, 559.2),
                  (0.0, 548.8, 0.0)]], "white", "room"),
    "back": ([[(549.6, 0.0, 559.2), (0.0, 0.0, 559.2), (0.0, 548.8, 559.2),
               (556.0, 548.8, 559.2)]], "white", "room"),
    "left_wall": ([[(552.8, 0.0, 0.0), (549.6, 0.0, 559.2), (556.0, 548.8, 559.2),
                    (556.0, 548.8, 0.0)]], "red", "room"),
    "right_wall": ([[(0.0, 0.0, 559.2), (0.0, 0.0, 0.0), (0.0, 548.8, 0.0),
                     (0.0, 548.8, 559.2)]], "green", "room"),
    "short_box": ([
        [(130.0, 165.0, 65.0), (82.0, 165.0, 225.0), (240.0, 165.0, 272.0), (290.0, 165.0, 114.0)],
        [(290.0, 0.0, 114.0), (290.0, 165.0, 114.0), (240.0, 165.0, 272.0), (240.0, 0.0, 272.0)],
        [(130.0, 0.0, 65.0), (130.0, 165.0, 65.0), (290.0, 165.0, 114.0), (290.0, 0.0, 114.0)],
        [(82.0, 0.0, 225.0), (82.0, 165.0, 225.0), (130.0, 165.0, 65.0), (130.0, 0.0, 65.0)],
        [(240.0, 0.0, 272.0), (240.0, 165.0, 272.0), (82.0, 165.0, 225.0), (82.0, 0.0, 225.0)],
    ], "white", "block"),
    "tall_box": ([
        [(423.0, 330.0, 247.0), (265.0, 330.0, 296.0), (314.0, 330.0, 456.0), (472.0, 330.0, 406.0)],
        [(423.0, 0.0, 247.0), (423.0, 330.0, 247.0), (472.0, 330.0, 406.0), (472.0, 0.0, 406.0)],
        [(472.0, 0.0, 406.0), (472.0, 330.0, 406.0), (314.0, 330.0, 456.0), (314.0, 0.0, 456.0)],
        [(314.0, 0.0, 456.0), (314.0, 330.0, 456.0), (265.0, 330.0, 296.0), (265.0, 0.0, 296.0)],
        [(265.0, 0.0, 296.0), (265.0, 330.0, 296.0), (423.0, 330.0, 247.0), (423.0, 0.0, 247.0)],
    ], "white", "block"),
    "light": ([[(343.0, 548.3, 227.0), (343.0, 548.3, 332.0), (213.0, 548.3, 332.0),
                (213.0, 548.3, 227.0)]], "light", "light"),
}

REFLECTANCE = {"white": "0.73, 0.73, 0.73", "red": "0.63, 0.065, 0.05",
               "green": "0.14, 0.45, 0.091", "light": "0.78, 0.78, 0.78"}
RADIANCE = "18.387, 10.9873, 2.75357"

# Sensors: (id, origin, target, up, x fov in degrees). All inside the room or at its opening;
# together they see every wall and every visible face of both blocks from several directions.
Y = (0, 1, 0)
SENSORS = [
    ("view_front", (278, 273, -1), (278, 273, 559), Y, 80),
    ("view_top", (278, 535, 280), (278, 0, 281), (0, 0, 1), 95),
    ("view_front_left", (540, 470, 15), (230, 90, 390), Y, 80),
    ("view_front_right", (15, 470, 15), (330, 90, 390), Y, 80),
    ("view_back_left", (540, 470, 545), (230, 90, 150), Y, 80),
    ("view_back_right", (15, 470, 545), (330, 90, 150), Y, 80),
    ("view_up", (278, 30, 15), (278, 548, 420), Y, 85),
    ("view_low_back", (278, 45, 548), (278, 90, 0), Y, 85),
    ("view_side_left", (548, 280, 280), (0, 200, 280), Y, 85),
    ("view_side_right", (8, 280, 280), (556, 200, 280), Y, 85),
    ("view_left_low", (545, 60, 20), (330, 150, 330), Y, 80),
    ("view_right_low", (12, 60, 20), (250, 150, 300), Y, 80),
    ("view_back_left_low", (545, 60, 545), (300, 150, 250), Y, 80),
    ("view_right_mid", (5, 250, 5), (200, 60, 200), Y, 80),
]
RES = 256


def sub(a, b):
    return tuple(x - y for x, y in zip(a, b))


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def check_orientation(name, quads, kind):
    pts = [p for q in quads for p in q]
    centroid = tuple(sum(c) / len(pts) for c in zip(*pts))
    for q in quads:
        n = cross(sub(q[1], q[0]), sub(q[2], q[0]))
        mid = tuple(sum(c) / 4 for c in zip(*q))
        if kind == "room":
            want = sub(CENTER, mid)
        elif kind == "block":
            want = sub(mid, centroid)
            if abs(n[1]) > 0.9 * math.sqrt(dot(n, n)):  # the top: up
                want = (0, 1, 0)
        else:
            want = (0, -1, 0)
        assert dot(n, want) > 0, f"{name}: a face points the wrong way"


def write_obj(name, quads):
    lines = [f"# {name}: Cornell box (published measurements), written by make_scene.py",
             "# one quad per face, 4 vertices each; fan-triangulated by the loader"]
    for q in quads:
        lines += [f"v {x:g} {y:g} {z:g}" for x, y, z in q]
    for i in range(len(quads)):
        lines.append("f " + " ".join(str(4 * i + k + 1) for k in range(4)))
    (HERE / "meshes" / f"{name}.obj").write_text("\n".join(lines) + "\n")


def sensor_xml(sid, origin, target, up, fov):
    f = lambda v: ", ".join(f"{c:g}" for c in v)  # noqa: E731
    return f"""    <sensor type="perspective" id="{sid}">
        <float name="fov" value="{fov:g}"/>
        <transform name="to_world"><lookat origin="{f(origin)}" target="{f(target)}" up="{f(up)}"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
            <string name="pixel_format" value="rgb"/>
        </film>
    </sensor>"""


def main():
    (HERE / "meshes").mkdir(exist_ok=True)
    for name, (quads, _, kind) in QUADS.items():
        check_orientation(name, quads, kind)
        write_obj(name, quads)
    out = ['<?xml version="1.0" encoding="utf-8"?>',
           "<!-- Cornell box: the published measurements and colours; written by make_scene.py",
           "     (edit that script, not this file). Units about mm: x green wall (0) to red wall",
           "     (556), y floor to ceiling (548.8), z open front (0) to back wall (559.2). -->",
           '<scene version="3.0.0">',
           '    <default name="spp" value="64"/>',
           f'    <default name="res" value="{RES}"/>',
           '    <default name="max_depth" value="-1"/>',
           "",
           '    <integrator type="path"><integer name="max_depth" value="$max_depth"/></integrator>',
           ""]
    out += [sensor_xml(*s) for s in SENSORS]
    out.append("")
    for key, value in REFLECTANCE.items():
        out.append(f'    <bsdf type="diffuse" id="bsdf_{key}"><rgb name="reflectance" value="{value}"/></bsdf>')
    out.append("")
    for name, (_, bsdf, kind) in QUADS.items():
        shape = [f'    <shape type="obj" id="{name}">',
                 f'        <string name="filename" value="meshes/{name}.obj"/>',
                 '        <boolean name="face_normals" value="true"/>',
                 f'        <ref id="bsdf_{bsdf}"/>']
        if kind == "light":
            shape.append(f'        <emitter type="area"><rgb name="radiance" value="{RADIANCE}"/></emitter>')
        out += shape + ["    </shape>"]
    out.append("</scene>")
    (HERE / "scene.xml").write_text("\n".join(out) + "\n")


if __name__ == "__main__":
    main()
