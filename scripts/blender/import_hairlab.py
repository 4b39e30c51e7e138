"""Opens hairlab's strands in Blender (tested with Debian's Blender 3.4.1).

    blender -b --factory-startup --python-exit-code 1 -P scripts/blender/import_hairlab.py -- \\
        PATH [--head MESH] [--errors FILE.ply] [--save OUT.blend]

(without -b, Blender opens with the scene loaded). PATH is a reconstruction
folder (its guides.hair and strands.hair become the objects "guides" and
"strands") or one strand file hairlab writes (.hair cyHair, .data
USC-HairSalon, .ply in the strand convention, which includes the per-point
errors of `hairlab evaluate --errors`); the object is named after the file.

- Each strand set is one hair curves object (Blender's `Curves` type, what
  its hair tools sculpt and render). Blender 3.4 cannot size a `Curves` from
  Python (`add_curves` arrived in 3.5), so the strands are built as one poly
  curve and converted with Blender's own operator; the poly curve is kept
  when the conversion is unavailable (then no point attributes).
- Units: metres (hairlab's files are in metres). Frame: hairlab's +y up and
  +z forward (the face looks along +z) become Blender's +z up and -y forward
  (Blender's front view looks at the face): (x, y, z) -> (x, -z, y), the
  mapping of Blender's own Y-up importers. Object transforms stay identity,
  so bounding boxes are the mapped file's.
- Radius: a file's radius (cyHair thickness / 2, PLY radius) when it has one,
  else 40 um (the bundled scenes' fibre radius).
- `--errors FILE.ply` (from `hairlab evaluate --errors`): its per-point values
  (error_mm, angle_deg, directed_angle_deg, true_strand, matched) become point
  attributes of the object with the same points (the guides, or PATH itself),
  and a material "hairlab_error" colours by error_mm (0 mm blue to 4 mm, the
  largest match distance, and beyond red), as the report's 3D view does.
- `--head MESH` (.obj or .ply; a synthetic capture has truth/head.obj): a
  mesh object "head" in the same frame.
- The factory scene's cube is removed and its camera aimed at the hair from
  the front; `--save OUT.blend` writes the scene.

Exits 1 with a message naming the file on bad input.
"""

import argparse
import math
import os
import struct
import sys

import numpy as np

try:
    import bpy
    import mathutils
except ImportError:  # the readers are usable outside Blender
    bpy = mathutils = None

DEFAULT_RADIUS_M = 4e-5


class InputError(Exception):
    pass


# ---------------------------------------------------------------- readers --

def _need(cond, path, *msg):
    if not cond:
        raise InputError(f"{path}: {''.join(str(m) for m in msg)}")


def read_cyhair(path):
    data = open(path, "rb").read()
    _need(len(data) >= 128, path, "shorter than the 128-byte cyHair header")
    _need(data[:4] == b"HAIR", path, "wrong magic; expected a cyHair .hair file")
    strands, npoints, flags, default_segments = struct.unpack_from("<4I", data, 4)
    _need(flags & 2, path, "no points array in the cyHair header")
    pos = 128
    if flags & 1:
        _need(len(data) >= pos + 2 * strands, path, "truncated segments array")
        counts = np.frombuffer(data, "<u2", strands, pos).astype(np.int64) + 1
        pos += 2 * strands
    else:
        counts = np.full(strands, default_segments + 1, np.int64)
    _need(counts.sum() == npoints, path, "segments add up to ", counts.sum(), " points, header says ",
          npoints)
    _need(len(data) >= pos + 12 * npoints, path, "truncated points array")
    points = np.frombuffer(data, "<f4", 3 * npoints, pos).reshape(-1, 3)
    pos += 12 * npoints
    radius = None
    if flags & 4:
        _need(len(data) >= pos + 4 * npoints, path, "truncated thickness array")
        radius = np.frombuffer(data, "<f4", npoints, pos) * 0.5
    return points, counts, radius, {}


def read_usc_data(path):
    data = open(path, "rb").read()
    _need(len(data) >= 4, path, "empty; expected a USC-HairSalon .data file")
    (strands,) = struct.unpack_from("<i", data, 0)
    _need(0 <= strands <= len(data) // 4, path, "invalid strand count ", strands)
    pos, counts, chunks = 4, [], []
    for i in range(strands):
        _need(pos + 4 <= len(data), path, "truncated at strand ", i)
        (n,) = struct.unpack_from("<i", data, pos)
        pos += 4
        _need(0 <= n and pos + 12 * n <= len(data), path, "truncated points of strand ", i)
        chunks.append(np.frombuffer(data, "<f4", 3 * n, pos))
        counts.append(n)
        pos += 12 * n
    _need(pos == len(data), path, "unexpected data after the last strand")
    points = np.concatenate(chunks).reshape(-1, 3) if chunks else np.zeros((0, 3), np.float32)
    return points, np.array(counts, np.int64), None, {}


_PLY_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2",
              "int16": "i2", "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4",
              "uint": "u4", "uint32": "u4", "float": "f4", "float32": "f4", "double": "f8",
              "float64": "f8"}


def read_ply(path):
    """{element name: {property: array}}; a list property gives a list of arrays."""
    data = open(path, "rb").read()
    _need(data.startswith(b"ply"), path, "wrong magic; expected a PLY file")
    end = data.find(b"end_header")
    _need(end >= 0, path, "no end_header line")
    body = data.index(b"\n", end) + 1
    fmt, elements = None, []
    for line in data[:end].decode("ascii", "replace").splitlines()[1:]:
        words = line.split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        if words[0] == "format":
            fmt = words[1]
        elif words[0] == "element":
            elements.append((words[1], int(words[2]), []))
        elif words[0] == "property":
            _need(elements, path, "property before any element")
            if words[1] == "list":
                _need(words[2] in _PLY_TYPES and words[3] in _PLY_TYPES, path,
                      "unknown type in: ", line)
                elements[-1][2].append((words[4], _PLY_TYPES[words[3]], _PLY_TYPES[words[2]]))
            else:
                _need(words[1] in _PLY_TYPES, path, "unknown type in: ", line)
                elements[-1][2].append((words[2], _PLY_TYPES[words[1]], None))
    _need(fmt in ("ascii", "binary_little_endian", "binary_big_endian"), path,
          "unknown or missing format line")
    out = {}
    if fmt == "ascii":
        tokens = data[body:].split()
        pos = 0
        for name, count, props in elements:
            cols = {p[0]: [] for p in props}
            if all(p[2] is None for p in props):
                n = count * len(props)
                _need(pos + n <= len(tokens), path, "data ends in element ", name)
                table = np.array(tokens[pos:pos + n], dtype=np.float64).reshape(count, len(props))
                pos += n
                out[name] = {p[0]: table[:, k].astype(p[1]) for k, p in enumerate(props)}
                continue
            for _ in range(count):
                for pname, ptype, ctype in props:
                    _need(pos < len(tokens), path, "data ends in element ", name)
                    if ctype is None:
                        cols[pname].append(float(tokens[pos]))
                        pos += 1
                    else:
                        k = int(tokens[pos])
                        cols[pname].append(np.array(tokens[pos + 1:pos + 1 + k], np.float64))
                        pos += 1 + k
            out[name] = {k: (np.array(v) if props[[p[0] for p in props].index(k)][2] is None else v)
                         for k, v in cols.items()}
        return out
    order = "<" if fmt == "binary_little_endian" else ">"
    pos = body
    for name, count, props in elements:
        if all(p[2] is None for p in props):
            dtype = np.dtype([(p[0], order + p[1]) for p in props])
            _need(pos + dtype.itemsize * count <= len(data), path, "data ends in element ", name)
            table = np.frombuffer(data, dtype, count, pos)
            pos += dtype.itemsize * count
            out[name] = {p[0]: table[p[0]].astype(p[1]) for p in props}
            continue
        # A list element: the fast path when every list has the first row's
        # length (triangle faces), else row by row.
        if len(props) == 1 and count > 0:
            pname, ptype, ctype = props[0]
            k = int(np.frombuffer(data, order + ctype, 1, pos)[0])
            dtype = np.dtype([("n", order + ctype), ("v", order + ptype, (k,))])
            if pos + dtype.itemsize * count <= len(data):
                table = np.frombuffer(data, dtype, count, pos)
                if np.all(table["n"] == k):
                    out[name] = {pname: list(table["v"].astype(ptype))}
                    pos += dtype.itemsize * count
                    continue
        cols = {p[0]: [] for p in props}
        for _ in range(count):
            for pname, ptype, ctype in props:
                if ctype is None:
                    size = np.dtype(ptype).itemsize
                    _need(pos + size <= len(data), path, "data ends in element ", name)
                    cols[pname].append(np.frombuffer(data, order + ptype, 1, pos)[0])
                    pos += size
                else:
                    csize = np.dtype(ctype).itemsize
                    _need(pos + csize <= len(data), path, "data ends in element ", name)
                    k = int(np.frombuffer(data, order + ctype, 1, pos)[0])
                    pos += csize
                    size = np.dtype(ptype).itemsize * k
                    _need(pos + size <= len(data), path, "data ends in element ", name)
                    cols[pname].append(np.frombuffer(data, order + ptype, k, pos))
                    pos += size
        out[name] = {k: (np.array(v) if props[[p[0] for p in props].index(k)][2] is None else v)
                     for k, v in cols.items()}
    return out


ERROR_ATTRIBUTES = (("error_mm", "FLOAT"), ("angle_deg", "FLOAT"),
                    ("directed_angle_deg", "FLOAT"), ("true_strand", "INT"), ("matched", "INT"))


def read_ply_strands(path):
    ply = read_ply(path)
    _need("vertex" in ply, path, 'no "element vertex"')
    strand = ply.get("strand") or ply.get("strands") or ply.get("curve")
    _need(strand is not None, path, 'no "element strand" (the strand convention: element strand '
          "with nsegs)")
    v = ply["vertex"]
    _need(all(c in v for c in "xyz"), path, "element vertex needs x, y and z")
    points = np.stack([v["x"], v["y"], v["z"]], axis=1).astype(np.float32)
    if "nsegs" in strand:
        counts = np.asarray(strand["nsegs"], np.int64) + 1
    else:
        _need("nverts" in strand, path, "element strand needs nsegs (or nverts)")
        counts = np.asarray(strand["nverts"], np.int64)
    _need(counts.sum() == len(points), path, "the strands hold ", counts.sum(),
          " points, element vertex has ", len(points))
    radius = v["radius"].astype(np.float32) if "radius" in v else None
    extra = {name: v[name] for name, _ in ERROR_ATTRIBUTES if name in v}
    return points, counts, radius, extra


def read_strands(path):
    ext = os.path.splitext(path)[1].lower()
    _need(os.path.isfile(path), path, "no such file")
    if ext == ".hair":
        return read_cyhair(path)
    if ext == ".data":
        return read_usc_data(path)
    if ext == ".ply":
        return read_ply_strands(path)
    raise InputError(f"{path}: unknown strand format (expected .hair, .data or .ply)")


def read_mesh(path):
    """(vertices Nx3, triangles Mx3) of an .obj or a .ply mesh."""
    _need(os.path.isfile(path), path, "no such file")
    ext = os.path.splitext(path)[1].lower()
    if ext == ".obj":
        verts, tris = [], []
        with open(path, "r", errors="replace") as f:
            for number, line in enumerate(f, 1):
                w = line.split()
                if not w:
                    continue
                if w[0] == "v":
                    _need(len(w) >= 4, path, "line ", number, ": a vertex needs x y z")
                    verts.append([float(w[1]), float(w[2]), float(w[3])])
                elif w[0] == "f":
                    idx = [int(t.split("/")[0]) for t in w[1:]]
                    idx = [i - 1 if i > 0 else len(verts) + i for i in idx]
                    _need(len(idx) >= 3, path, "line ", number, ": a face needs 3 vertices")
                    for k in range(1, len(idx) - 1):  # fan-triangulate polygons
                        tris.append([idx[0], idx[k], idx[k + 1]])
        v, t = np.array(verts, np.float32).reshape(-1, 3), np.array(tris, np.int64).reshape(-1, 3)
    elif ext == ".ply":
        ply = read_ply(path)
        _need("vertex" in ply and "face" in ply, path, "a mesh PLY needs elements vertex and face")
        pv = ply["vertex"]
        v = np.stack([pv["x"], pv["y"], pv["z"]], axis=1).astype(np.float32)
        faces = ply["face"].get("vertex_indices") or ply["face"].get("vertex_index")
        _need(faces is not None, path, "element face needs vertex_indices")
        tris = []
        for f in faces:
            for k in range(1, len(f) - 1):
                tris.append([f[0], f[k], f[k + 1]])
        t = np.array(tris, np.int64).reshape(-1, 3)
    else:
        raise InputError(f"{path}: unknown mesh format (expected .obj or .ply)")
    _need(len(v) > 0 and len(t) > 0, path, "no vertices or no faces")
    _need(t.min() >= 0 and t.max() < len(v), path, "a face refers to a vertex that does not exist")
    _need(np.isfinite(v).all(), path, "non-finite vertex coordinates")
    return v, t


def to_blender(points):
    """hairlab (x, y up, z forward) -> Blender (x, -z, y): +y up becomes +z up."""
    p = np.asarray(points, np.float32)
    return np.stack([p[:, 0], -p[:, 2], p[:, 1]], axis=1)


# ------------------------------------------------------------- scene side --

def _error_material():
    mat = bpy.data.materials.get("hairlab_error") or bpy.data.materials.new("hairlab_error")
    mat.use_nodes = True
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    nodes.clear()
    attr = nodes.new("ShaderNodeAttribute")
    attr.attribute_name = "error_mm"
    ramp_in = nodes.new("ShaderNodeMapRange")
    ramp_in.inputs["From Min"].default_value = 0.0
    ramp_in.inputs["From Max"].default_value = 4.0
    ramp = nodes.new("ShaderNodeValToRGB")
    elems = ramp.color_ramp.elements
    # The report's scale: blue, cyan, yellow, red at 0, 1/3, 2/3 and 1.
    elems[0].color = (0.10, 0.30, 1.00, 1.0)
    elems[1].color = (1.00, 0.10, 0.05, 1.0)
    elems.new(1 / 3).color = (0.10, 0.88, 0.88, 1.0)
    elems.new(2 / 3).color = (0.96, 0.89, 0.10, 1.0)
    bsdf = nodes.new("ShaderNodeBsdfPrincipled")
    out = nodes.new("ShaderNodeOutputMaterial")
    links.new(attr.outputs["Fac"], ramp_in.inputs["Value"])
    links.new(ramp_in.outputs["Result"], ramp.inputs["Fac"])
    links.new(ramp.outputs["Color"], bsdf.inputs["Base Color"])
    links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
    return mat


def make_curves_object(name, points, counts, radius, collection):
    """A hair curves object (poly curve if the conversion is unavailable)."""
    keep = counts > 0
    if not keep.all():
        print(f"import_hairlab: {name}: {int((~keep).sum())} strands without points skipped")
    counts = counts[keep]
    pts = to_blender(points)
    if radius is None:
        radius = np.full(len(pts), DEFAULT_RADIUS_M, np.float32)
    curve = bpy.data.curves.new(name, "CURVE")
    curve.dimensions = "3D"
    co = np.ones((len(pts), 4), np.float32)
    co[:, :3] = pts
    start = 0
    for n in counts:
        spline = curve.splines.new("POLY")
        spline.points.add(int(n) - 1)
        spline.points.foreach_set("co", co[start:start + n].ravel())
        spline.points.foreach_set("radius", radius[start:start + n])
        start += n
    obj = bpy.data.objects.new(name, curve)
    collection.objects.link(obj)
    if not hasattr(bpy.types, "Curves"):
        return obj
    view_layer = bpy.context.view_layer
    for o in view_layer.objects:
        o.select_set(False)
    obj.select_set(True)
    view_layer.objects.active = obj
    try:
        result = bpy.ops.object.convert(target="CURVES")
    except (RuntimeError, TypeError) as e:
        print(f"import_hairlab: {name}: kept as a poly curve ({e})")
        return obj
    converted = view_layer.objects.active
    if "FINISHED" not in result or converted.type != "CURVES":
        print(f"import_hairlab: {name}: kept as a poly curve (conversion did not run)")
        return obj
    converted.name = name
    converted.data.name = name
    tilt = converted.data.attributes.get("tilt")
    if tilt is not None:  # all zero: hair has no tilt to keep
        converted.data.attributes.remove(tilt)
    return converted


def add_point_attributes(obj, values, path):
    if obj.type != "CURVES":
        raise InputError(f"{path}: {obj.name} is a poly curve here; point attributes need hair "
                         "curves (Blender 3.3 or later)")
    data = obj.data
    for name, kind in ERROR_ATTRIBUTES:
        if name not in values:
            continue
        array = np.asarray(values[name])
        _need(len(array) == len(data.points), path, name, " has ", len(array), " values for ",
              len(data.points), " points of ", obj.name)
        if name in data.attributes:
            data.attributes.remove(data.attributes[name])
        attr = data.attributes.new(name, kind, "POINT")
        attr.data.foreach_set("value", array.astype(np.float32 if kind == "FLOAT" else np.int32))
    data.materials.clear()
    data.materials.append(_error_material())


def import_head(path, collection):
    verts, tris = read_mesh(path)
    mesh = bpy.data.meshes.new("head")
    mesh.from_pydata(to_blender(verts).tolist(), [], tris.tolist())
    mesh.validate()
    mesh.update()
    obj = bpy.data.objects.new("head", mesh)
    collection.objects.link(obj)
    return obj


def frame_scene(objects):
    """Removes the factory cube, aims the camera at the objects from the front."""
    cube = bpy.data.objects.get("Cube")
    if cube is not None and cube.type == "MESH":
        bpy.data.objects.remove(cube, do_unlink=True)
    corners = []
    for o in objects:
        corners.extend(o.matrix_world @ mathutils.Vector(c) for c in o.bound_box)
    if not corners:
        return
    lo = np.min(np.array(corners), axis=0)
    hi = np.max(np.array(corners), axis=0)
    centre, size = (lo + hi) / 2, float(max(hi - lo))
    camera = bpy.data.objects.get("Camera")
    if camera is not None and camera.type == "CAMERA":
        fov = camera.data.angle
        distance = 0.6 * size / math.tan(fov / 2) + (hi[1] - lo[1]) / 2
        camera.location = (centre[0], centre[1] - distance, centre[2])
        camera.rotation_euler = (math.pi / 2, 0.0, 0.0)
        camera.data.clip_start = distance / 100
    light = bpy.data.objects.get("Light")
    if light is not None and light.type == "LIGHT":
        light.location = (centre[0] + size, centre[1] - 2 * size, centre[2] + 2 * size)
        if light.data.type == "POINT":
            # The factory light's 1000 W lit the cube from 7.2 m: keep that exposure.
            light.data.energy = 1000.0 * (3.0 * size / 7.2) ** 2


def parse_args(argv):
    argv = argv[argv.index("--") + 1:] if "--" in argv else []
    p = argparse.ArgumentParser(prog="import_hairlab.py",
                                description="hairlab strands into Blender (see the file's header)")
    p.add_argument("path", help="reconstruction folder, or a .hair/.data/.ply strand file")
    p.add_argument("--head", help="head mesh (.obj or .ply), hairlab's world frame")
    p.add_argument("--errors", help="per-point errors of `hairlab evaluate --errors` (.ply)")
    p.add_argument("--save", help="write the scene to this .blend")
    return p.parse_args(argv)


def main(argv):
    args = parse_args(argv)
    if os.path.isdir(args.path):
        sources = [("guides", os.path.join(args.path, "guides.hair")),
                   ("strands", os.path.join(args.path, "strands.hair"))]
        present = [(n, f) for n, f in sources if os.path.isfile(f)]
        _need(present, args.path, "not a reconstruction folder (no guides.hair, no strands.hair)")
    else:
        present = [(os.path.splitext(os.path.basename(args.path))[0], args.path)]
    errors = read_ply_strands(args.errors) if args.errors else None
    if errors is not None:
        _need("error_mm" in errors[3], args.errors,
              "no error_mm property (expected a file of `hairlab evaluate --errors`)")
    collection = bpy.data.collections.new("hairlab")
    bpy.context.scene.collection.children.link(collection)
    bpy.context.scene.unit_settings.system = "METRIC"
    bpy.context.scene.unit_settings.scale_length = 1.0
    objects, with_errors = [], None
    for name, path in present:
        points, counts, radius, extra = read_strands(path)
        obj = make_curves_object(name, points, counts, radius, collection)
        objects.append(obj)
        print(f"import_hairlab: {path}: {len(counts)} strands, {len(points)} points -> "
              f"{obj.type} object '{obj.name}'")
        if extra:
            add_point_attributes(obj, extra, path)
        if errors is not None and with_errors is None and len(points) == len(errors[0]):
            with_errors = obj
    if errors is not None:
        _need(with_errors is not None, args.errors, "its ", len(errors[0]),
              " points match no imported strand set's point count (",
              ", ".join(str(len(o.data.points)) if o.type == "CURVES" else o.name
                        for o in objects), ")")
        add_point_attributes(with_errors, errors[3], args.errors)
        print(f"import_hairlab: {args.errors}: error attributes on '{with_errors.name}'")
    if args.head:
        objects.append(import_head(args.head, collection))
        print(f"import_hairlab: {args.head}: head mesh")
    frame_scene(objects)
    # The poly curves the conversion left without users would still be
    # written into the .blend (doubling its size).
    bpy.data.orphans_purge(do_local_ids=True, do_linked_ids=False, do_recursive=True)
    if args.save:
        out = os.path.abspath(args.save)
        bpy.ops.wm.save_as_mainfile(filepath=out, check_existing=False, compress=True)
        print(f"import_hairlab: wrote {out}")


if __name__ == "__main__":
    try:
        main(sys.argv)
    except (InputError, OSError, ValueError) as e:
        print(f"import_hairlab: error: {e}", file=sys.stderr)
        sys.exit(1)
