#!/usr/bin/env python3
"""Writes the scene suites configs/scenes/door/*.yaml and configs/scenes/tabletop/*.yaml.

The YAML files are the product (they are committed and reviewed); this script is how they were
made, so that a change to, say, the door lighting is one edit here. Plain Python 3, no packages.
Deterministic: every scene draws its variations from random.Random(<scene name>).

    python3 configs/scenes/make_suites.py            # rewrites both suites in place

Frames (docs/sim.md): base frame z up. Door scenes: the door's front face is the plane x = 0.5 m,
the camera looks along +x from about 0.5 m, image right = -y. Tabletop scenes: the table top is
z = 0.72 m around (0.6, 0, 0.72).
"""
import math
import os
import random

HERE = os.path.dirname(os.path.abspath(__file__))


def fmt(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        s = f"{v:.5f}".rstrip("0").rstrip(".")
        return s if s not in ("-0", "") else "0"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(fmt(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k}: {fmt(x)}" for k, x in v.items()) + "}"
    return str(v)


def emit(scene, path, header):
    out = [f"# {line}".rstrip() for line in header.strip().splitlines()]
    out.append(f"name: {scene['name']}")
    out.append(f"seed: {scene['seed']}")
    if "sensor" in scene:
        out.append(f"sensor: {fmt(scene['sensor'])}")
    out.append("materials:")
    for k, m in scene["materials"].items():
        out.append(f"  {k}: {fmt(m)}")
    out.append("lights:")
    out.append(f"  ambient: {fmt(scene['ambient'])}")
    out.append("  points:")
    for light in scene["lights"]:
        out.append(f"    - {fmt(light)}")
    if "projector" in scene:
        out.append(f"projector: {fmt(scene['projector'])}")
    out.append("objects:")
    for o in scene["objects"]:
        if "parts" not in o:
            out.append(f"  - {fmt(o)}")
            continue
        head = {k: v for k, v in o.items() if k != "parts"}
        first = True
        for k, v in head.items():
            out.append(("  - " if first else "    ") + f"{k}: {fmt(v)}")
            first = False
        out.append("    parts:")
        for p in o["parts"]:
            out.append(f"      - {fmt(p)}")
    out.append(f"trajectory: {fmt(scene['trajectory'])}")
    with open(path, "w") as f:
        f.write("\n".join(out) + "\n")


def r3(v):
    return [round(x, 5) for x in v]


# ------------------------------------------------------------------------------------------------
# Door suite: the thesis' 7 handles on its 3 doors (2.4.1, figure 2.9), plus partial views with a
# protruding wall (figure 2.11).

DOORS = {
    # flat paint: almost featureless (figure 2.9(c))
    "paint": {"texture": "flat", "color": 0.86},
    # monochrome paint on wood grain: visible but weak texture (figure 2.9(b))
    "painted": {"texture": "painted_wood", "color": 0.84, "color2": 0.62, "scale_m": 0.006,
                "contrast": 0.14},
    # strong wood texture (figure 2.9(a))
    "wood": {"texture": "wood", "color": [0.62, 0.42, 0.24], "color2": [0.32, 0.19, 0.09],
             "scale_m": 0.007, "contrast": 1.0, "specular": 0.05, "shininess": 10},
}

HANDLE_MATERIALS = {
    # polished brass: strong highlights and a mirrored room that move with the viewpoint
    "gold": {"texture": "flat", "color": [0.86, 0.68, 0.3], "specular": 1.2, "shininess": 120,
             "reflectivity": 0.55},
    # satin chrome
    "chrome": {"texture": "flat", "color": 0.7, "specular": 0.9, "shininess": 60,
               "reflectivity": 0.4},
    # brushed steel: fine streaks, broad highlights
    "brushed": {"texture": "noise", "color": 0.62, "color2": 0.5, "scale_m": 0.0008,
                "contrast": 0.5, "specular": 0.5, "shininess": 25, "reflectivity": 0.2},
    "keyhole": {"texture": "flat", "color": 0.05},
}


def rose(x0=0.0, r=0.027, t=0.009):
    return {"shape": "cylinder", "radius_m": r, "length_m": t, "position_m": [x0 - t / 2, 0, 0],
            "axis": [1, 0, 0]}


def keyhole(x_front, material="keyhole"):
    """A keyhole on a front face at x = x_front (the face's outward normal is -x)."""
    return [
        {"shape": "cylinder", "radius_m": 0.0022, "length_m": 0.002,
         "position_m": [x_front - 0.0005, 0, 0.0022], "axis": [1, 0, 0], "material": material},
        {"shape": "box", "size_m": [0.002, 0.0018, 0.0065],
         "position_m": [x_front - 0.0005, 0, -0.0015], "material": material},
    ]


def spherical_knob(lock):
    parts = [rose(),
             {"shape": "cylinder", "radius_m": 0.008, "length_m": 0.026,
              "position_m": [-0.009 - 0.013, 0, 0], "axis": [1, 0, 0]},
             {"shape": "sphere", "radius_m": 0.027, "position_m": [-0.057, 0, 0]}]
    if lock:
        parts.append({"shape": "cylinder", "radius_m": 0.0075, "length_m": 0.004,
                      "position_m": [-0.0835, 0, 0], "axis": [1, 0, 0]})
        parts += keyhole(-0.0855)
    return parts


def lever(lock):
    parts = [rose(r=0.026),
             {"shape": "cylinder", "radius_m": 0.011, "length_m": 0.05,
              "position_m": [-0.009 - 0.025, 0, 0], "axis": [1, 0, 0]},
             {"shape": "box", "size_m": [0.013, 0.11, 0.018], "position_m": [-0.0525, 0.055, 0]},
             {"shape": "cylinder", "radius_m": 0.009, "length_m": 0.013,
              "position_m": [-0.0525, 0.11, 0], "axis": [1, 0, 0]}]
    if lock:
        parts += keyhole(-0.059)
    return parts


def cylindrical_knob():
    return [rose(),
            {"shape": "cylinder", "radius_m": 0.009, "length_m": 0.02,
             "position_m": [-0.009 - 0.01, 0, 0], "axis": [1, 0, 0]},
            {"shape": "cylinder", "radius_m": 0.028, "length_m": 0.028,
             "position_m": [-0.029 - 0.014, 0, 0], "axis": [1, 0, 0]}]


HANDLES = {
    "gold-knob-lock": ("gold", lambda: spherical_knob(True)),
    "gold-knob": ("gold", lambda: spherical_knob(False)),
    "lever-lock": ("brushed", lambda: lever(True)),
    "lever": ("brushed", lambda: lever(False)),
    "cylinder-knob": ("brushed", cylindrical_knob),
    "metal-knob-lock": ("chrome", lambda: spherical_knob(True)),
    "metal-knob": ("chrome", lambda: spherical_knob(False)),
}

DOOR_HEADER = """Door suite (thesis 2.4): {what}.
Generated by configs/scenes/make_suites.py; the door's front face is x = 0.5 m, image right = -y.
Render: armeye sim render {path} --out /tmp/{name}"""


def door_scene(name, door, handle, rng, edge_m, frame, wall=None, cam_offset=(0.0, 0.0),
               what=""):
    hmat, make = HANDLES[handle]
    materials = {"door": DOORS[door], "handle": HANDLE_MATERIALS[hmat],
                 "keyhole": HANDLE_MATERIALS["keyhole"],
                 "frame": {"texture": "flat", "color": 0.9, "specular": 0.05, "shininess": 8},
                 "wall": {"texture": "noise", "color": 0.8, "color2": 0.74, "scale_m": 0.004,
                          "contrast": 0.6}}
    handle_z = 1.0
    objects = [
        {"name": "door", "role": "door", "shape": "box", "size_m": [0.04, 0.9, 2.0],
         "position_m": [0.52, round(-edge_m + 0.45, 5), 1.0], "material": "door"},
    ]
    if frame:
        # The jamb casing beside the door's lock edge, 2 cm proud of the door, top to bottom.
        objects.append({"name": "frame", "role": "support", "shape": "box",
                        "size_m": [0.04, 0.07, 2.2],
                        "position_m": [0.5, round(-edge_m - 0.003 - 0.035, 5), 1.1],
                        "material": "frame"})
    if wall:
        # A piece of wall protruding from the door plane (figure 2.3, right-hand side).
        y_edge, depth = wall
        objects.append({"name": "wall", "role": "support", "shape": "box",
                        "size_m": [depth + 0.1, 0.4, 2.6],
                        "position_m": [round(0.5 - depth + (depth + 0.1) / 2, 5),
                                       round(y_edge - 0.2, 5), 1.3],
                        "material": "wall"})
    objects.append({"name": handle, "role": "handle", "position_m": [0.5, 0.0, handle_z],
                    "material": "handle", "parts": make()})
    # Levers reach 11 cm toward the hinge side (+y): aim between hub and tip.
    is_lever = handle.startswith("lever")
    dist = rng.uniform(0.52, 0.56) if is_lever and frame else rng.uniform(0.46, 0.54)
    yaw = math.radians(rng.uniform(-8.0, 8.0))
    dy = (0.04 if is_lever else 0.0) + rng.uniform(-0.01, 0.01) + cam_offset[0]
    dz = rng.uniform(-0.01, 0.01) + cam_offset[1]
    target = [0.5, dy, handle_z + dz]
    cam = [target[0] - dist * math.cos(yaw), target[1] - dist * math.sin(yaw),
           target[2] + rng.uniform(-0.02, 0.02)]
    light = [rng.uniform(-0.2, 0.2), rng.uniform(0.1, 0.6), rng.uniform(1.5, 2.1)]
    scene = {
        "name": name, "seed": rng.randrange(1, 1 << 30),
        "materials": materials, "ambient": round(rng.uniform(0.25, 0.35), 3),
        "lights": [{"position_m": r3(light), "intensity": round(rng.uniform(0.6, 0.8), 3),
                    "reference_distance_m": 0.9},
                   {"position_m": r3([-0.3, -1.2, 2.4]), "intensity": 0.15,
                    "reference_distance_m": 1.5, "shadows": False}],
        "objects": objects,
        "trajectory": {"position_m": r3(cam), "look_at_m": r3(target), "step_m": 0.01,
                       "count": 17},
    }
    path = os.path.join("configs", "scenes", "door", name + ".yaml")
    emit(scene, os.path.join(HERE, "door", name + ".yaml"),
         DOOR_HEADER.format(what=what, path=path, name=name))


def door_suite():
    os.makedirs(os.path.join(HERE, "door"), exist_ok=True)
    for door in DOORS:
        for i, handle in enumerate(HANDLES):
            name = f"{door}-{handle}"
            rng = random.Random(name)
            # The lock edge of the door is in view (with its frame) in about half of the scenes.
            framed = (i + len(door)) % 2 == 0
            if handle.startswith("lever"):
                edge = rng.uniform(0.055, 0.06) if framed else rng.uniform(0.11, 0.2)
            else:
                edge = rng.uniform(0.06, 0.075) if framed else rng.uniform(0.13, 0.2)
            door_scene(name, door, handle, rng, edge, framed,
                       what=f"{handle} handle on the {door} door" +
                       (", door frame in view" if framed else ""))
    # Figure 2.11: the handle partly outside the view, a wall edge protruding from the door plane.
    door_scene("partial-lever-wall", "painted", "lever", random.Random("partial-1"), 0.075, False,
               wall=(-0.078, 0.06), cam_offset=(-0.045, 0.0),
               what="lever cut by the left image edge, protruding wall on the right")
    door_scene("partial-knob-wall", "paint", "gold-knob", random.Random("partial-2"), 0.075,
               False, wall=(-0.065, 0.08), cam_offset=(0.0, -0.065),
               what="knob cut by the top image edge, protruding wall on the right")
    door_scene("partial-lever-lock-wood", "wood", "lever-lock", random.Random("partial-3"), 0.06,
               True, wall=(-0.14, 0.1), cam_offset=(-0.05, 0.05),
               what="lever with lock cut by the left and bottom edges, frame and wall")


# ------------------------------------------------------------------------------------------------
# Tabletop suite (thesis 3.7): projector on, camera 0.6-1.0 m away looking down at 30-60 degrees.

TABLE_Z = 0.72
CENTER = (0.6, 0.0)

TABLE_MATERIALS = {
    "wood_table": {"texture": "wood", "color": [0.6, 0.43, 0.27], "color2": [0.42, 0.28, 0.16],
                   "scale_m": 0.01, "contrast": 0.7, "specular": 0.1, "shininess": 15},
    "white_table": {"texture": "flat", "color": 0.85},
    "gray_table": {"texture": "noise", "color": 0.55, "color2": 0.47, "scale_m": 0.01,
                   "contrast": 0.5},
    "checker_table": {"texture": "checker", "color": 0.85, "color2": 0.2, "scale_m": 0.02},
    "sand": {"texture": "sand", "color": [0.78, 0.68, 0.5], "color2": [0.55, 0.45, 0.3],
             "scale_m": 0.0012},
}

OBJECT_MATERIALS = {
    "cardboard": {"texture": "noise", "color": [0.72, 0.56, 0.38], "color2": [0.58, 0.43, 0.28],
                  "scale_m": 0.006, "contrast": 0.6},
    "red_print": {"texture": "noise", "color": [0.75, 0.2, 0.15], "color2": [0.9, 0.8, 0.3],
                  "scale_m": 0.015, "contrast": 0.9},
    "blue_print": {"texture": "checker", "color": [0.2, 0.35, 0.75], "color2": [0.85, 0.85, 0.9],
                   "scale_m": 0.012, "contrast": 0.8},
    "white": {"texture": "flat", "color": 0.85},
    "ceramic": {"texture": "flat", "color": 0.88, "specular": 0.4, "shininess": 60},
    "can_metal": {"texture": "noise", "color": [0.7, 0.1, 0.1], "color2": [0.85, 0.85, 0.85],
                  "scale_m": 0.02, "contrast": 0.8, "specular": 0.7, "shininess": 40,
                  "reflectivity": 0.15},
    "green_plastic": {"texture": "flat", "color": [0.2, 0.6, 0.25], "specular": 0.3,
                      "shininess": 30},
    "yellow_plastic": {"texture": "flat", "color": [0.9, 0.78, 0.2], "specular": 0.3,
                       "shininess": 30},
    "plush": {"texture": "noise", "color": [0.55, 0.38, 0.22], "color2": [0.45, 0.3, 0.17],
              "scale_m": 0.002, "contrast": 0.7},
    "rock": {"texture": "noise", "color": [0.5, 0.46, 0.42], "color2": [0.32, 0.3, 0.28],
             "scale_m": 0.004, "contrast": 0.8},
    "sandy_rock": {"texture": "sand", "color": [0.72, 0.62, 0.46], "color2": [0.5, 0.42, 0.3],
                   "scale_m": 0.0015},
    "checker_obj": {"texture": "checker", "color": 0.85, "color2": 0.2, "scale_m": 0.02},
    "board": {"texture": "noise", "color": 0.66, "color2": 0.58, "scale_m": 0.01,
              "contrast": 0.5},
}


def on_table(x, y, z=TABLE_Z):
    return [round(CENTER[0] + x, 5), round(CENTER[1] + y, 5), round(z, 5)]


def box_obj(name, size, pos, yaw, material, z0=TABLE_Z, extra=None):
    o = {"name": name, "shape": "box", "size_m": r3(size),
         "position_m": [pos[0], pos[1], round(z0 + size[2] / 2, 5)],
         "rpy_deg": [0, 0, round(yaw, 2)], "material": material}
    if extra:
        o.update(extra)
    return o


def can_obj(name, r, h, pos, material, z0=TABLE_Z):
    return {"name": name, "shape": "cylinder", "radius_m": r, "length_m": h,
            "position_m": [pos[0], pos[1], round(z0 + h / 2, 5)], "material": material}


def ball_obj(name, r, pos, material, z0=TABLE_Z):
    return {"name": name, "shape": "sphere", "radius_m": r,
            "position_m": [pos[0], pos[1], round(z0 + r, 5)], "material": material}


def cup_obj(name, r, h, pos, yaw, material, wall=0.004, segments=14, z0=TABLE_Z):
    """A hollow cup: a bottom disc, a ring of thin wall slabs and a handle."""
    parts = [{"shape": "cylinder", "radius_m": r, "length_m": 0.006,
              "position_m": [0, 0, 0.003]}]
    chord = 2 * r * math.tan(math.pi / segments) + 0.001
    for k in range(segments):
        a = 2 * math.pi * k / segments
        parts.append({"shape": "box", "size_m": r3([wall, chord, h]),
                      "position_m": r3([(r - wall / 2) * math.cos(a), (r - wall / 2) * math.sin(a),
                                        h / 2]),
                      "rpy_deg": [0, 0, round(math.degrees(a), 3)]})
    parts.append({"shape": "capsule", "radius_m": 0.005, "length_m": h * 0.45,
                  "position_m": [round(r + 0.018, 5), 0, round(h * 0.5, 5)]})
    parts.append({"shape": "capsule", "radius_m": 0.005, "length_m": 0.02,
                  "position_m": [round(r + 0.008, 5), 0, round(h * 0.78, 5)], "axis": [1, 0, 0]})
    parts.append({"shape": "capsule", "radius_m": 0.005, "length_m": 0.02,
                  "position_m": [round(r + 0.008, 5), 0, round(h * 0.22, 5)], "axis": [1, 0, 0]})
    return {"name": name, "position_m": [pos[0], pos[1], round(z0, 5)],
            "rpy_deg": [0, 0, round(yaw, 2)], "material": material, "parts": parts}


def plate_obj(name, r, pos, material, z0=TABLE_Z):
    return {"name": name, "position_m": [pos[0], pos[1], round(z0, 5)], "material": material,
            "parts": [{"shape": "cylinder", "radius_m": round(r * 0.6, 5), "length_m": 0.006,
                       "position_m": [0, 0, 0.003]},
                      {"shape": "cylinder", "radius_m": r, "length_m": 0.004,
                       "position_m": [0, 0, 0.008]}]}


def bottle_obj(name, r, h, pos, material, z0=TABLE_Z):
    return {"name": name, "position_m": [pos[0], pos[1], round(z0, 5)], "material": material,
            "parts": [{"shape": "cylinder", "radius_m": r, "length_m": h,
                       "position_m": [0, 0, round(h / 2, 5)]},
                      {"shape": "capsule", "radius_m": round(r * 0.4, 5),
                       "length_m": round(h * 0.3, 5), "position_m": [0, 0, round(h * 1.1, 5)]}]}


def toy_obj(name, pos, yaw, material, z0=TABLE_Z):
    """A plush toy: ellipsoid body, spherical head and ears."""
    return {"name": name, "position_m": [pos[0], pos[1], round(z0, 5)],
            "rpy_deg": [0, 0, round(yaw, 2)], "material": material,
            "parts": [{"shape": "ellipsoid", "radii_m": [0.03, 0.035, 0.04],
                       "position_m": [0, 0, 0.039]},
                      {"shape": "sphere", "radius_m": 0.026, "position_m": [0, 0, 0.1]},
                      {"shape": "sphere", "radius_m": 0.01, "position_m": [0, 0.02, 0.125]},
                      {"shape": "sphere", "radius_m": 0.01, "position_m": [0, -0.02, 0.125]}]}


def rock_obj(name, rng, pos, bury, material, z0=TABLE_Z):
    """An ellipsoidal rock with `bury` (0-1) of its height below the surface z0."""
    radii = [rng.uniform(0.018, 0.035), rng.uniform(0.015, 0.03), rng.uniform(0.01, 0.02)]
    zc = z0 + radii[2] * (1 - 2 * bury)
    return {"name": name, "shape": "ellipsoid", "radii_m": r3(radii),
            "position_m": [pos[0], pos[1], round(zc, 5)],
            "rpy_deg": [round(rng.uniform(-15, 15), 2), round(rng.uniform(-15, 15), 2),
                        round(rng.uniform(0, 180), 2)], "material": material}


def spread(rng, n, radius, min_gap, spread_m=0.075):
    """n positions (table offsets) at least radius_i + radius_j + min_gap apart."""
    pts = []
    for i in range(n):
        for _ in range(500):
            p = (rng.uniform(-spread_m, spread_m), rng.uniform(-spread_m * 1.2, spread_m * 1.2))
            if all(math.hypot(p[0] - q[0], p[1] - q[1]) >= radius[i] + rr + min_gap
                   for q, rr in zip(pts, radius)):
                break
        pts.append(p)
    return [on_table(x, y)[:2] for x, y in pts]


TABLE_HEADER = """Tabletop suite (thesis 3.7), category "{cat}": {what}.
Generated by configs/scenes/make_suites.py; table top z = {z} m, projector on.
Render: armeye sim render {path} --out /tmp/{name}"""


def table_scene(name, cat, what, table_material, objects, rng, supports=None, elev=None,
                dist=None):
    elev = elev if elev is not None else rng.uniform(32, 58)
    dist = dist if dist is not None else rng.uniform(0.62, 0.95)
    az = math.radians(rng.uniform(-25, 25))
    target = on_table(rng.uniform(-0.01, 0.01), rng.uniform(-0.01, 0.01), TABLE_Z + 0.02)
    e = math.radians(elev)
    cam = [target[0] - dist * math.cos(e) * math.cos(az), target[1] - dist * math.cos(e) *
           math.sin(az), target[2] + dist * math.sin(e)]
    proj = [cam[0] + 0.03, cam[1] + 0.06, cam[2] + 0.1]
    used = {table_material}
    for o in objects + (supports or []):
        used.add(o["material"])
        for p in o.get("parts", []):
            if "material" in p:
                used.add(p["material"])
    mats = {**TABLE_MATERIALS, **OBJECT_MATERIALS}
    table = {"name": "table", "role": "support", "shape": "box", "size_m": [1.2, 0.9, 0.04],
             "position_m": [CENTER[0], CENTER[1], TABLE_Z - 0.02], "material": table_material}
    floor = {"name": "floor", "role": "support", "shape": "plane", "position_m": [0, 0, 0],
             "material": "gray_table"}
    used.add("gray_table")
    scene = {
        "name": name, "seed": rng.randrange(1, 1 << 30),
        "materials": {k: mats[k] for k in sorted(used)},
        "ambient": round(rng.uniform(0.22, 0.3), 3),
        "lights": [{"position_m": r3([CENTER[0] + rng.uniform(-0.4, 0.1),
                                      rng.uniform(-0.5, 0.5), TABLE_Z + rng.uniform(0.9, 1.3)]),
                    "intensity": round(rng.uniform(0.55, 0.7), 3), "reference_distance_m": 1.0},
                   {"position_m": r3([CENTER[0] - 0.8, rng.uniform(-1, 1), TABLE_Z + 1.5]),
                    "intensity": 0.2, "reference_distance_m": 1.5, "shadows": False}],
        "projector": {"position_m": r3(proj), "look_at_m": r3(target), "fov_deg": 30,
                      "resolution_px": 512, "dot_density": 0.3, "intensity": 0.35,
                      "reference_distance_m": 1.0},
        "objects": [table, floor] + (supports or []) + objects,
        "trajectory": {"position_m": r3(cam), "look_at_m": r3(target), "step_m": 0.01,
                       "count": 17},
    }
    path = os.path.join("configs", "scenes", "tabletop", name + ".yaml")
    emit(scene, os.path.join(HERE, "tabletop", name + ".yaml"),
         TABLE_HEADER.format(cat=cat, what=what, z=TABLE_Z, path=path, name=name))


def tabletop_suite():
    os.makedirs(os.path.join(HERE, "tabletop"), exist_ok=True)
    R = random.Random

    # Single objects.
    singles = [
        ("single-box", "wood_table", lambda rng: [box_obj("box", [0.07, 0.05, 0.09], on_table(0, 0)[:2], rng.uniform(0, 90), "cardboard")]),
        ("single-can", "gray_table", lambda rng: [can_obj("can", 0.033, 0.12, on_table(0, 0)[:2], "can_metal")]),
        ("single-ball", "white_table", lambda rng: [ball_obj("ball", 0.035, on_table(0, 0)[:2], "yellow_plastic")]),
        ("single-mug", "wood_table", lambda rng: [cup_obj("mug", 0.04, 0.09, on_table(0, 0)[:2], rng.uniform(0, 360), "ceramic")]),
        ("single-toy", "gray_table", lambda rng: [toy_obj("toy", on_table(0, 0)[:2], rng.uniform(-40, 40), "plush")]),
    ]
    for name, table, make in singles:
        rng = R(name)
        table_scene(name, "single objects", "one object on a table", table, make(rng), rng)

    # Clutter: several objects of several kinds, close together.
    for i in range(5):
        name = f"clutter-{i + 1}"
        rng = R(name)
        kinds = ["box", "can", "ball", "mug", "bottle", "toy", "book"]
        rng.shuffle(kinds)
        n = 4 + i % 3
        radii = {"box": 0.045, "can": 0.035, "ball": 0.03, "mug": 0.06, "bottle": 0.03,
                 "toy": 0.04, "book": 0.07}
        pos = spread(rng, n, [radii[k] for k in kinds[:n]], 0.006, 0.085)
        objs = []
        for k, p in zip(kinds[:n], pos):
            if k == "box":
                objs.append(box_obj("box", [0.06, 0.045, 0.08], p, rng.uniform(0, 90), "red_print"))
            elif k == "can":
                objs.append(can_obj("can", 0.03, 0.11, p, "can_metal"))
            elif k == "ball":
                objs.append(ball_obj("ball", 0.028, p, "green_plastic"))
            elif k == "mug":
                objs.append(cup_obj("mug", 0.035, 0.08, p, rng.uniform(0, 360), "ceramic"))
            elif k == "bottle":
                objs.append(bottle_obj("bottle", 0.025, 0.12, p, "green_plastic"))
            elif k == "toy":
                objs.append(toy_obj("toy", p, rng.uniform(0, 360), "plush"))
            else:
                objs.append(box_obj("book", [0.1, 0.07, 0.02], p, rng.uniform(0, 90), "blue_print"))
        table_scene(name, "clutter", f"{n} objects close together", rng.choice(["wood_table", "gray_table"]), objs, rng)

    # Objects touching: faces or sides in contact.
    for i in range(4):
        name = f"touching-{i + 1}"
        rng = R(name)
        yaw = rng.uniform(0, 60)
        c, s = math.cos(math.radians(yaw)), math.sin(math.radians(yaw))
        def at(u, v):
            return on_table(u * c - v * s, u * s + v * c)[:2]
        if i == 0:
            objs = [box_obj("box-a", [0.06, 0.05, 0.08], at(-0.03, 0), yaw, "red_print"),
                    box_obj("box-b", [0.06, 0.05, 0.06], at(0.03, 0), yaw, "cardboard")]
        elif i == 1:
            objs = [can_obj("can-a", 0.03, 0.11, at(-0.03, 0), "can_metal"),
                    can_obj("can-b", 0.03, 0.11, at(0.03, 0), "can_metal")]
        elif i == 2:
            objs = [cup_obj("cup-a", 0.035, 0.08, at(-0.035, 0), 180 + yaw, "ceramic"),
                    cup_obj("cup-b", 0.035, 0.08, at(0.035, 0), yaw, "ceramic")]
        else:
            objs = [box_obj("box", [0.07, 0.07, 0.07], at(-0.02, 0), yaw, "cardboard"),
                    ball_obj("ball", 0.03, at(0.045, 0.0), "yellow_plastic"),
                    can_obj("can", 0.03, 0.1, at(-0.02, 0.065), "can_metal")]
        what = {0: "two boxes face to face", 1: "two cans side by side (tops level, thesis scene 11)",
                2: "two cups touching", 3: "a box, a ball and a can in contact"}[i]
        table_scene(name, "objects touching", what, "wood_table" if i % 2 else "gray_table", objs, rng)

    # Resting on another object of similar appearance.
    for i in range(4):
        name = f"stacked-{i + 1}"
        rng = R(name)
        p = on_table(0, 0)[:2]
        yaw = rng.uniform(0, 90)
        if i == 0:
            objs = [box_obj("box-low", [0.1, 0.08, 0.05], p, yaw, "cardboard"),
                    box_obj("box-high", [0.06, 0.05, 0.04], p, yaw + rng.uniform(-20, 20), "cardboard", z0=TABLE_Z + 0.05)]
        elif i == 1:
            objs = [box_obj("book-a", [0.14, 0.1, 0.022], p, yaw, "blue_print"),
                    box_obj("book-b", [0.12, 0.09, 0.02], p, yaw + 15, "blue_print", z0=TABLE_Z + 0.022)]
        elif i == 2:
            objs = [box_obj("box", [0.11, 0.09, 0.05], p, yaw, "white"),
                    cup_obj("cup", 0.03, 0.07, p, rng.uniform(0, 360), "white", z0=TABLE_Z + 0.05)]
        else:
            objs = [box_obj("crate", [0.12, 0.1, 0.04], p, yaw, "red_print"),
                    box_obj("box", [0.05, 0.05, 0.05], [p[0] + 0.01, p[1]], yaw + 30, "red_print", z0=TABLE_Z + 0.04),
                    ball_obj("ball", 0.025, [p[0] - 0.03, p[1] + 0.08], "red_print")]
        table_scene(name, "resting on a similar object", "an object on another of the same appearance", "gray_table", objs, rng)

    # Same appearance as the surface: checker on checker, uniform on uniform.
    for i in range(5):
        name = f"camouflage-{i + 1}"
        rng = R(name)
        checker = i < 3
        mat = "checker_obj" if checker else "white"
        table = "checker_table" if checker else "white_table"
        pos = spread(rng, 3, [0.045, 0.04, 0.035], 0.01)
        objs = [box_obj("box", [0.07, 0.06, 0.05], pos[0], rng.uniform(0, 90), mat),
                can_obj("can", 0.03, 0.08, pos[1], mat),
                ball_obj("ball", 0.03, pos[2], mat)] if i % 2 == 0 else [
                box_obj("box", [0.08, 0.08, 0.04], pos[0], rng.uniform(0, 90), mat),
                cup_obj("cup", 0.035, 0.07, pos[1], rng.uniform(0, 360), mat),
                box_obj("slab", [0.06, 0.04, 0.015], pos[2], rng.uniform(0, 90), mat)]
        table_scene(name, "same appearance as the surface",
                    "checker objects on a checker table" if checker else "white objects on a white table",
                    table, objs, rng)

    # Rocks partly buried in sand.
    for i in range(4):
        name = f"rocks-sand-{i + 1}"
        rng = R(name)
        n = 2 + i
        pos = spread(rng, n, [0.035] * n, 0.004 if i >= 2 else 0.03)
        bury = [0.1, 0.3, 0.5, 0.7][i]
        objs = [rock_obj(f"rock-{k + 1}", rng, p, min(0.85, bury + rng.uniform(-0.1, 0.1)),
                         "sandy_rock" if (k + i) % 2 else "rock") for k, p in enumerate(pos)]
        table_scene(name, "rocks in sand", f"{n} rocks buried about {int(bury * 100)} % in sand",
                    "sand", objs, rng)

    # Objects on a surface that is not the dominant plane: a tilted board, a shelf box.
    for i in range(4):
        name = f"off-plane-{i + 1}"
        rng = R(name)
        tilt = [15, 25, 0, 0][i]
        if tilt:
            t = math.radians(tilt)
            # The board's near edge rests on the table, its far edge on a wedge.
            board_c = on_table(0.0, 0.0, TABLE_Z + 0.11 * math.sin(t) + 0.006 * math.cos(t))
            wedge_h = round(0.22 * math.sin(t), 5)
            support = [{"name": "board", "role": "support", "shape": "box", "size_m": [0.22, 0.3, 0.012],
                        "position_m": board_c, "rpy_deg": [0, -tilt, 0], "material": "board"},
                       box_obj("wedge", [0.03, 0.28, wedge_h], on_table(0.1, 0)[:2], 0, "board", extra={"role": "support"})]

            def on_board(u, v, h):
                # the point (u, v) of the board's top face: board centre + Ry(-tilt) (u, v, 0.006)
                c, s = math.cos(t), math.sin(t)
                return [round(board_c[0] + c * u - s * 0.006, 5), round(board_c[1] + v, 5),
                        round(board_c[2] + s * u + c * 0.006, 5)]
            pa, pb = on_board(-0.03, -0.04, 0), on_board(0.03, 0.05, 0)
            objs = [{"name": "box", "position_m": pa, "rpy_deg": [0, -tilt, 0], "material": "red_print",
                     "parts": [{"shape": "box", "size_m": [0.05, 0.05, 0.06], "position_m": [0, 0, 0.03]}]},
                    {"name": "can", "position_m": pb, "rpy_deg": [0, -tilt, 0], "material": "can_metal",
                     "parts": [{"shape": "cylinder", "radius_m": 0.028, "length_m": 0.07, "position_m": [0, 0, 0.035]}]}]
            what = f"objects on a board tilted {tilt} degrees"
        else:
            h = [0, 0, 0.09, 0.06][i]
            shelf_c = on_table(0.01, -0.03)
            support = [{"name": "shelf", "role": "support", "shape": "box", "size_m": [0.16, 0.13, h],
                        "position_m": [shelf_c[0], shelf_c[1], round(TABLE_Z + h / 2, 5)], "material": "board"}]
            objs = [ball_obj("ball", 0.026, [shelf_c[0], shelf_c[1] - 0.02], "yellow_plastic", z0=TABLE_Z + h),
                    box_obj("box", [0.045, 0.04, 0.05], [shelf_c[0] + 0.02, shelf_c[1] + 0.035], rng.uniform(0, 90), "cardboard", z0=TABLE_Z + h),
                    can_obj("can", 0.028, 0.09, on_table(-0.02, 0.09)[:2], "can_metal")]
            what = f"objects on a {int(h * 100)} cm box top and one on the table"
        table_scene(name, "surface that is not the dominant plane", what, "wood_table", objs, rng, supports=support)

    # Thin objects: cups, plates, a pen, a sheet of cardboard.
    for i in range(4):
        name = f"thin-{i + 1}"
        rng = R(name)
        if i == 0:
            pos = spread(rng, 2, [0.05, 0.05], 0.01)
            objs = [cup_obj("cup-a", 0.038, 0.075, pos[0], rng.uniform(0, 360), "ceramic"),
                    cup_obj("cup-b", 0.032, 0.06, pos[1], rng.uniform(0, 360), "blue_print")]
            what = "two thin-walled cups"
        elif i == 1:
            objs = [plate_obj("plate", 0.09, on_table(0, 0)[:2], "ceramic"),
                    cup_obj("cup", 0.032, 0.065, on_table(0.01, 0.01)[:2], rng.uniform(0, 360), "ceramic", z0=TABLE_Z + 0.01)]
            what = "a cup on a plate"
        elif i == 2:
            objs = [{"name": "pen", "shape": "capsule", "radius_m": 0.005, "length_m": 0.13,
                     "position_m": on_table(-0.02, 0.0, TABLE_Z + 0.005), "axis": [1, 0.4, 0], "material": "green_plastic"},
                    box_obj("card", [0.09, 0.06, 0.002], on_table(0.03, 0.04)[:2], rng.uniform(0, 90), "white"),
                    plate_obj("saucer", 0.06, on_table(0.02, -0.06)[:2], "white")]
            what = "a pen, a card and a saucer"
        else:
            pos = spread(rng, 3, [0.045, 0.04, 0.03], 0.005)
            objs = [cup_obj("cup", 0.035, 0.08, pos[0], rng.uniform(0, 360), "yellow_plastic"),
                    bottle_obj("bottle", 0.02, 0.1, pos[1], "green_plastic"),
                    plate_obj("plate", 0.05, pos[2], "ceramic")]
            what = "a cup, a slim bottle and a small plate"
        table_scene(name, "thin objects", what, "gray_table" if i % 2 else "wood_table", objs, rng)


if __name__ == "__main__":
    door_suite()
    tabletop_suite()
