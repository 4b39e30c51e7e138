"""scripts/blender/import_hairlab.py in headless Blender (Debian's 3.4.1) on
the demo's reconstruction (scripts/demo.sh's outputs): the objects' curve
and point counts must be those `hairlab info --json` gives for the files,
their bounding boxes the files' boxes mapped to Blender's frame
((x, y, z) -> (x, -z, y)), the errors a point attribute equal to the file's,
the head the OBJ's mesh; a single strand file imports the same way; bad
input exits 1 naming the file.

Usage: blender_import_test.py HAIRLAB DEMO_DIR WORK_DIR
(DEMO_DIR: with recon/, errors.ply and capture/truth/head.obj.)
Exit 77 (CTest: skipped) with a message when blender is not installed.
"""
import json
import os
import shutil
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE = os.path.dirname(os.path.dirname(HERE))
IMPORTER = os.path.join(SOURCE, "scripts", "blender", "import_hairlab.py")
sys.path.insert(0, os.path.dirname(IMPORTER))
import import_hairlab  # noqa: E402  (its readers need no Blender)

failures = []


def check(cond, what):
    print(("ok    " if cond else "FAIL  ") + what)
    if not cond:
        failures.append(what)


def blender(*args, expect=0):
    cmd = ["blender", "-b", "--factory-startup", "--python-exit-code", "1", *args]
    start = time.monotonic()
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    print(f"  ({time.monotonic() - start:.1f} s) {' '.join(cmd)}")
    if (r.returncode == 0) != (expect == 0):
        print(r.stdout[-3000:], r.stderr[-3000:])
    return r


def info(hairlab, path):
    return json.loads(subprocess.run([hairlab, "info", path, "--json"], check=True,
                                     capture_output=True, text=True).stdout)


def to_blender_box(b):
    lo, hi = b["min"], b["max"]
    return [lo[0], -hi[2], lo[1]], [hi[0], -lo[2], hi[1]]


def check_strands(name, obj, facts):
    check(obj is not None, f"{name}: object present")
    if obj is None:
        return
    check(obj["type"] == "CURVES", f"{name}: a hair curves object (got {obj['type']})")
    check(obj.get("curves") == facts["strands"],
          f"{name}: {obj.get('curves')} curves, hairlab info: {facts['strands']}")
    check(obj.get("points") == facts["points"],
          f"{name}: {obj.get('points')} points, hairlab info: {facts['points']}")
    lo, hi = to_blender_box(facts["bounds_m"])
    d = max(np.abs(np.array(obj["bounds_min"]) - lo).max(), np.abs(np.array(obj["bounds_max"]) - hi).max())
    check(d < 1e-5, f"{name}: bounding box {obj['bounds_min']}..{obj['bounds_max']} is the file's "
                    f"mapped to Blender ({lo}..{hi}), off by {d:.2e} m")


def main():
    hairlab, demo, work = sys.argv[1:4]
    if shutil.which("blender") is None:
        print("SKIPPED: blender is not installed (Debian: apt-get install blender; CI installs it "
              "with HAIRLAB_SETUP_EXTRAS=1)")
        return 77
    os.makedirs(work, exist_ok=True)
    recon = os.path.join(demo, "recon")
    errors = os.path.join(demo, "errors.ply")
    head = os.path.join(demo, "capture", "truth", "head.obj")
    blend = os.path.join(work, "scene.blend")
    dump = os.path.join(work, "scene.json")
    for f in (blend, dump):
        if os.path.exists(f):
            os.remove(f)

    r = blender("-P", IMPORTER, "--", recon, "--head", head, "--errors", errors, "--save", blend)
    check(r.returncode == 0, "the import of the reconstruction folder exits 0")
    check(os.path.isfile(blend), f"it wrote {blend}")
    r = subprocess.run(["blender", "-b", blend, "--python-exit-code", "1", "-P",
                        os.path.join(HERE, "blender_dump_scene.py"), "--", dump],
                       capture_output=True, text=True, timeout=600)
    check(r.returncode == 0, "the saved scene opens and is read from inside Blender")
    if r.returncode != 0:
        print(r.stdout[-3000:], r.stderr[-3000:])
        return 1
    scene = json.load(open(dump))["objects"]
    print("  scene:", {k: v["type"] for k, v in scene.items()})
    check_strands("guides", scene.get("guides"), info(hairlab, os.path.join(recon, "guides.hair")))
    check_strands("strands", scene.get("strands"), info(hairlab, os.path.join(recon, "strands.hair")))

    # The errors: a point attribute of the guides, value for value the file's.
    _, _, _, extra = import_hairlab.read_ply_strands(errors)
    attrs = scene.get("guides", {}).get("attributes", {})
    for name in ("error_mm", "angle_deg", "directed_angle_deg", "true_strand", "matched"):
        a = attrs.get(name)
        check(a is not None and a["domain"] == "POINT", f"guides: point attribute {name}")
        if a is not None:
            want = float(np.nansum(extra[name].astype(np.float64)))
            check(abs(a["sum"] - want) <= 1e-4 * max(1.0, abs(want)),
                  f"guides: {name} sums to {a['sum']:.6g}, the file's {want:.6g}")
    check("hairlab_error" in scene.get("guides", {}).get("materials", []),
          "guides: the error material")

    # The head: the OBJ's vertices and triangles, in the same frame.
    verts, tris = import_hairlab.read_mesh(head)
    h = scene.get("head")
    check(h is not None and h["type"] == "MESH", "head: a mesh object")
    if h is not None:
        check(h["vertices"] == len(verts) and h["triangles"] == len(tris),
              f"head: {h['vertices']} vertices, {h['triangles']} triangles; the OBJ has "
              f"{len(verts)} and {len(tris)}")
        mapped = import_hairlab.to_blender(verts)
        d = np.abs(np.array(h["bounds_max"]) - mapped.max(axis=0)).max()
        check(d < 1e-5, f"head: bounding box mapped like the strands (off by {d:.2e} m)")
        check(h["bounds_max"][2] > 0.1, f"head: its top is up (Blender z {h['bounds_max'][2]:.3f} m)")

    # A single strand file: the .data conversion of the guides, and the errors
    # file itself (a strand PLY), each imported on its own.
    data = os.path.join(work, "guides.data")
    subprocess.run([hairlab, "convert", os.path.join(recon, "guides.hair"), data], check=True,
                   capture_output=True)
    for path, name in ((data, "guides"), (errors, "errors")):
        blend2 = os.path.join(work, name + "_single.blend")
        dump2 = os.path.join(work, name + "_single.json")
        r = blender("-P", IMPORTER, "--", path, "--save", blend2)
        check(r.returncode == 0, f"the import of {os.path.basename(path)} exits 0")
        subprocess.run(["blender", "-b", blend2, "--python-exit-code", "1", "-P",
                        os.path.join(HERE, "blender_dump_scene.py"), "--", dump2],
                       capture_output=True, timeout=600)
        objs = json.load(open(dump2))["objects"] if os.path.exists(dump2) else {}
        check_strands(f"{os.path.basename(path)} alone", objs.get(name), info(hairlab, path))

    # Bad input: a clear message naming the file, exit 1.
    missing = os.path.join(work, "no_such.hair")
    r = blender("-P", IMPORTER, "--", missing, expect=1)
    check(r.returncode == 1 and "no_such.hair: no such file" in r.stderr,
          "a missing file exits 1 and names it")
    wrong = os.path.join(work, "wrong.hair")
    with open(wrong, "wb") as f:
        f.write(b"NOTHAIR" + bytes(200))
    r = blender("-P", IMPORTER, "--", wrong, expect=1)
    check(r.returncode == 1 and "wrong.hair: wrong magic" in r.stderr, "a wrong magic exits 1")
    r = blender("-P", IMPORTER, "--", data, "--errors", errors)
    check(r.returncode == 0, "errors onto a file with the same points (the .data guides) attach")
    r = blender("-P", IMPORTER, "--", os.path.join(recon, "strands.hair"), "--errors", errors,
                expect=1)
    check(r.returncode == 1 and "match no imported strand set" in r.stderr,
          "errors whose points match nothing exit 1")

    print(f"{len(failures)} failed" if failures else "all checks passed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
