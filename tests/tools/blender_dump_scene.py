"""Run inside Blender on a saved scene: writes what the scene holds as JSON.

    blender -b SCENE.blend --python-exit-code 1 -P blender_dump_scene.py -- OUT.json

Per object: type, curve and point counts (hair curves), vertex and triangle
counts (meshes), the world-space bounding box of its points, its point
attributes and, for float attributes, their sum and count (so a test can
compare them with the file they came from), and its materials.
"""
import json
import sys

import bpy
import numpy as np


def points_of(obj):
    if obj.type == "CURVES":
        p = np.empty(len(obj.data.points) * 3, np.float32)
        obj.data.position_data.foreach_get("vector", p)
        return p.reshape(-1, 3)
    if obj.type == "MESH":
        p = np.empty(len(obj.data.vertices) * 3, np.float32)
        obj.data.vertices.foreach_get("co", p)
        return p.reshape(-1, 3)
    if obj.type == "CURVE":
        pts = [list(pt.co)[:3] for s in obj.data.splines for pt in s.points]
        return np.array(pts, np.float32).reshape(-1, 3)
    return np.zeros((0, 3), np.float32)


def main():
    out_path = sys.argv[sys.argv.index("--") + 1]
    scene = {"objects": {}}
    for obj in bpy.data.objects:
        entry = {"type": obj.type,
                 "materials": [s.material.name for s in obj.material_slots if s.material]}
        pts = points_of(obj)
        if len(pts):
            world = np.array(obj.matrix_world, np.float64)
            hom = np.c_[pts.astype(np.float64), np.ones(len(pts))] @ world.T
            entry["bounds_min"] = hom[:, :3].min(axis=0).tolist()
            entry["bounds_max"] = hom[:, :3].max(axis=0).tolist()
        if obj.type == "CURVES":
            entry["curves"] = len(obj.data.curves)
            entry["points"] = len(obj.data.points)
            attrs = {}
            for a in obj.data.attributes:
                info = {"domain": a.domain, "data_type": a.data_type}
                if a.domain == "POINT" and a.data_type in ("FLOAT", "INT"):
                    v = np.empty(len(a.data), np.float64 if a.data_type == "FLOAT" else np.int64)
                    buf = np.empty(len(a.data), np.float32 if a.data_type == "FLOAT" else np.int32)
                    a.data.foreach_get("value", buf)
                    v[:] = buf
                    info["sum"] = float(np.nansum(v))
                    info["count"] = int(len(v))
                attrs[a.name] = info
            entry["attributes"] = attrs
        elif obj.type == "MESH":
            obj.data.calc_loop_triangles()
            entry["vertices"] = len(obj.data.vertices)
            entry["triangles"] = len(obj.data.loop_triangles)
        elif obj.type == "CURVE":
            entry["curves"] = len(obj.data.splines)
            entry["points"] = int(sum(len(s.points) for s in obj.data.splines))
        scene["objects"][obj.name] = entry
    with open(out_path, "w") as f:
        json.dump(scene, f, indent=1)


main()
