"""The demo's reconstruction report in headless Chromium (Debian's chromium,
software WebGL through SwiftShader): no JavaScript error on the console, the
3D view's canvas reports the vertices it drew (`data-drawn-vertices`) equal
to what the files say is shown at first (the guides' segments in the errors
file and the head's triangles), pixels that differ from its background, and
a screenshot. Then the child-strand toggle clicked: the count grows by the
segments of every k-th strand of strands.hair (k the stride the page states).
Then a sweep report: two clicks on a metric's column header sort its rows
high to low.

Usage: report_browser_test.py DEMO_DIR WORK_DIR HAIRLAB
(DEMO_DIR: scripts/demo.sh's output folder, with report.html, errors.ply,
recon/strands.hair and capture/truth/head.obj.)
Exit 77 (CTest: skipped) with a message when chromium is not installed.
"""
import json
import os
import re
import shutil
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(SOURCE, "scripts", "blender"))
import import_hairlab  # noqa: E402  (its PLY and OBJ readers)

FLAGS = ["--headless", "--no-sandbox", "--use-gl=swiftshader", "--enable-unsafe-swiftshader",
         "--enable-logging=stderr", "--v=0", "--hide-scrollbars"]
# Console lines that are not the page's own: the GL driver's performance notes.
NOT_ERRORS = re.compile(r"GL Driver Message \(OpenGL, Performance")


def chromium(binary, work, url, *extra):
    cmd = [binary, *FLAGS, f"--user-data-dir={os.path.join(work, 'profile')}", *extra, url]
    start = time.monotonic()
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    if r.returncode != 0 or ("--dump-dom" in extra and "<html" not in r.stdout):
        print(f"  chromium exited {r.returncode} without a page; its stderr ends:\n{r.stderr[-2000:]}")
    return r, time.monotonic() - start


def segments(counts):
    return int((counts[counts > 0] - 1).sum())


def main():
    demo, work, hairlab = (os.path.abspath(a) for a in sys.argv[1:4])
    report = os.path.join(demo, "report.html")
    errors = os.path.join(demo, "errors.ply")
    head = os.path.join(demo, "capture", "truth", "head.obj")
    children = os.path.join(demo, "recon", "strands.hair")
    binary = shutil.which("chromium") or shutil.which("chromium-browser")
    if binary is None:
        print("SKIPPED: chromium is not installed (Debian: apt-get install chromium; CI installs "
              "it with HAIRLAB_SETUP_EXTRAS=1)")
        return 77
    os.makedirs(work, exist_ok=True)
    url = "file://" + os.path.abspath(report)
    failures = []

    def check(cond, what):
        print(("ok    " if cond else "FAIL  ") + what)
        if not cond:
            failures.append(what)

    size = os.path.getsize(report)
    check(size < 20e6, f"the demo's report (the default scene's) is under 20 MB: {size / 1e6:.1f} MB")
    r, seconds = chromium(binary, work, url, "--virtual-time-budget=30000", "--dump-dom")
    print(f"  --dump-dom took {seconds:.1f} s")
    check(r.returncode == 0, "chromium --dump-dom exits 0")
    console = [l for l in r.stderr.splitlines() if ":CONSOLE" in l]
    js_errors = [l for l in console if not NOT_ERRORS.search(l)]
    for l in console:
        print("  console:", l[:300])
    check(not js_errors, f"no JavaScript message on the console ({len(js_errors)} found)")
    canvas = re.search(r"<canvas[^>]*id=\"hl-canvas\"[^>]*>", r.stdout)
    check(canvas is not None, "the page has the 3D view's canvas")
    tag = canvas.group(0) if canvas else ""
    m = re.search(r'data-drawn-vertices="(\d+)"', tag)
    check(m is not None, "the canvas carries data-drawn-vertices once drawn")
    # Shown at first: the guides (2 vertices a segment) and the head (3 a triangle).
    _, counts, _, _ = import_hairlab.read_ply_strands(errors)
    _, guide_counts, _, _ = import_hairlab.read_cyhair(os.path.join(demo, "recon", "guides.hair"))
    check(np.array_equal(counts, guide_counts[guide_counts > 0]),
          f"errors.ply holds every guide of guides.hair ({len(counts)} strands)")
    _, tris = import_hairlab.read_mesh(head)
    want = segments(counts) * 2 + 3 * len(tris)
    if m:
        check(int(m.group(1)) == want,
              f"data-drawn-vertices {m.group(1)} = 2 x guide segments + 3 x head triangles = {want}")
    t = re.search(r'data-first-frame-ms="(\d+)"', tag)
    print(f"  first frame drawn {t.group(1) if t else '?'} ms after navigation started")
    p = re.search(r'data-drawn-pixels="(\d+)"', tag)
    check(p is not None and int(p.group(1)) > 1000,
          f"the canvas shows something ({p.group(1) if p else 'no'} pixels off the background)")

    shot = os.path.join(work, "report.png")
    if os.path.exists(shot):
        os.remove(shot)
    r, seconds = chromium(binary, work, url, "--virtual-time-budget=30000",
                          "--window-size=1280,1400", f"--screenshot={shot}")
    print(f"  --screenshot took {seconds:.1f} s: {shot}")
    check(os.path.isfile(shot) and os.path.getsize(shot) > 20000, "a screenshot was taken")

    # The child strands shown: the toggle clicked after the first frame.
    page = open(report, encoding="utf-8").read()
    stride = re.search(r"child strands: (?:all of|1 strand in (\d+) of) (\d+) \((\d+) shown\)", page)
    check(stride is not None, "the page says how the child strands are subsampled")
    if stride:
        k = int(stride.group(1) or 1)
        _, child_counts, _, _ = import_hairlab.read_cyhair(children)
        picked = child_counts[::k]
        check(int(stride.group(2)) == len(child_counts) and int(stride.group(3)) == len(picked),
              f"the page's child strands ({stride.group(0)}) are every {k}-th of the "
              f"{len(child_counts)} of strands.hair: {len(picked)}")
        clicked = os.path.join(work, "report_children.html")
        click = ('<script>const box = Array.from(document.querySelectorAll("#hl-view3d input"))'
                 '.find(b => b.parentElement.textContent.includes("child strands"));'
                 'box.checked = true; box.dispatchEvent(new Event("change"));</script></body>')
        with open(clicked, "w", encoding="utf-8") as f:
            f.write(page.replace("</body>", click))
        r, seconds = chromium(binary, work, "file://" + clicked, "--virtual-time-budget=30000",
                              "--dump-dom")
        js_errors = [l for l in r.stderr.splitlines() if ":CONSOLE" in l and not NOT_ERRORS.search(l)]
        check(not js_errors, f"no JavaScript message with the child strands shown ({js_errors[:3]})")
        c = re.search(r'<canvas[^>]*id="hl-canvas"[^>]*data-drawn-vertices="(\d+)"', r.stdout)
        more = 2 * segments(picked)
        check(c is not None and int(c.group(1)) == want + more,
              f"with the child strands: data-drawn-vertices {c.group(1) if c else 'none'} = "
              f"{want} + 2 x {more // 2} child segments ({seconds:.1f} s)")

    # The sweep report's table, sorted in the browser.
    sweep = os.path.join(work, "sweep")
    os.makedirs(sweep, exist_ok=True)
    values = [0.31, 0.72, 0.05, 0.58, 0.44]
    with open(os.path.join(sweep, "rows.jsonl"), "w") as f:
        for i, v in enumerate(values):
            f.write(json.dumps({"config_hash": f"h{i}", "status": "ok", "scene": "default",
                                "seed": 1, "options": {"connect3d.a": i},
                                "strands.f1.3mm_30deg": v}) + "\n")
    subprocess.run([hairlab, "report", "--sweep", sweep], check=True, capture_output=True)
    page = open(os.path.join(sweep, "report.html")).read()
    click = ('<script>const th = Array.from(document.querySelectorAll("table.sortable th"))'
             '.find(h => h.textContent === "strands.f1.3mm_30deg"); th.click(); th.click();'
             '</script></body>')
    clicked = os.path.join(sweep, "clicked.html")
    with open(clicked, "w") as f:
        f.write(page.replace("</body>", click))
    r, _ = chromium(binary, work, "file://" + clicked, "--virtual-time-budget=5000", "--dump-dom")
    table = r.stdout[r.stdout.find('class="sortable"'):]
    shown = [float(x) for x in re.findall(r"<td>(0\.\d+)</td>", table)]
    check(shown == sorted(values, reverse=True), f"the sweep table sorts high to low: {shown}")
    print(f"{len(failures)} failed" if failures else "all checks passed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
