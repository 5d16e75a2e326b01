"""Mitsuba 3 (llvm_ad_spectral) on the scene of experiments/cornell_box.yaml, for a
side-by-side timing with `cargo bench --bench render` (issue 4).

Same geometry (data/cornell_box/cornell_box.obj, mm -> m, the lamp 0.1 mm below the
ceiling), the measured reflectances and lamp spectrum, 256x256, 39.3077 deg, path tracer
with max depth 8 (path segments) and Russian roulette from depth 5. relMSE is computed as in
benches/render.rs: mean over pixels and RGB of (x - r)^2 / (r^2 + 1e-4), both images scaled
so the reference's mean is 1 (and again at 0.123, the mean of Mitsuba's image in its own
units, where the issue's figures are quoted), the reference's own noise subtracted, at the same operating
point (1024 spp against a 4096-spp reference). The reference is kept in
target/bench-reference/ like the Rust bench's.

Needs `pip install mitsuba` and Debian's libllvm19. Usage:
    python3 bench/mitsuba_cornell.py [SPP] [REF_SPP] [SAMPLER]
SAMPLER is Mitsuba's sampler plugin for the timed render: `independent` (Mitsuba's default,
and the default here) or e.g. `multijitter`, `ldsampler` (stratified, like our Sobol points).
"""
import csv
import os
import sys
import tempfile
import time

import drjit as dr
import mitsuba as mi
import numpy as np

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
DATA = os.path.join(ROOT, "data", "cornell_box")
GROUPS = {
    "white_walls": (["floor", "ceiling", "back_wall"], "white"),
    "green_wall": (["right_wall"], "green"),
    "red_wall": (["left_wall"], "red"),
    "light": (["light"], "white"),
    "blocks": (["short_block", "tall_block"], "white"),
}


def read_obj(path):
    """Objects of the OBJ as {name: [face vertex lists]} (global vertex indices)."""
    verts, objects, name = [], {}, None
    for line in open(path):
        t = line.split()
        if not t:
            continue
        if t[0] == "v":
            verts.append([float(x) for x in t[1:4]])
        elif t[0] == "o":
            name = t[1]
            objects[name] = []
        elif t[0] == "f":
            objects[name].append([int(x.split("/")[0]) - 1 for x in t[1:]])
    return verts, objects


def write_group(path, verts, objects, names, dy):
    with open(path, "w") as f:
        out = []
        for n in names:
            for face in objects[n]:
                base = len(out)
                for i in face:
                    x, y, z = verts[i]
                    out.append((x / 1000, (y + dy) / 1000, z / 1000))
                    f.write("v %r %r %r\n" % out[-1])
                for k in range(1, len(face) - 1):
                    f.write("f %d %d %d\n" % (base + 1, base + k + 1, base + k + 2))


def spectrum(rows, column):
    return {"type": "spectrum", "value": [(float(r["wavelength_nm"]), float(r[column])) for r in rows]}


def scene_dict(tmp, sampler="independent"):
    verts, objects = read_obj(os.path.join(DATA, "cornell_box.obj"))
    refl = list(csv.DictReader(open(os.path.join(DATA, "reflectance_4nm.csv"))))
    lamp = list(csv.DictReader(open(os.path.join(DATA, "light_emission.csv"))))
    d = {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": 8, "rr_depth": 5},
        "sensor": {
            "type": "perspective",
            "fov": 39.3077,
            "fov_axis": "y",
            "to_world": mi.ScalarTransform4f().look_at(origin=[0.278, 0.273, -0.8], target=[0.278, 0.273, 0.0], up=[0, 1, 0]),
            "sampler": {"type": sampler, "sample_count": 16},
            "film": {"type": "hdrfilm", "width": 256, "height": 256, "rfilter": {"type": "box"}, "pixel_format": "rgb"},
        },
    }
    for group, (names, material) in GROUPS.items():
        path = os.path.join(tmp, group + ".obj")
        write_group(path, verts, objects, names, -0.1 if group == "light" else 0.0)
        shape = {"type": "obj", "filename": path, "bsdf": {"type": "diffuse", "reflectance": spectrum(refl, material)}}
        if group == "light":
            shape["emitter"] = {"type": "area", "radiance": spectrum(lamp, "emission")}
        d[group] = shape
    return d


def rel_mse(x, r, mean=1.0):
    """relMSE with both images scaled so that r's mean is `mean` (Mitsuba's own units: 0.123)."""
    s = r.mean() / mean
    x, r = x / s, r / s
    return float(np.mean((x - r) ** 2 / (r * r + 1e-4)))


def main():
    spp = int(sys.argv[1]) if len(sys.argv) > 1 else 1024
    ref_spp = int(sys.argv[2]) if len(sys.argv) > 2 else 4096
    sampler = sys.argv[3] if len(sys.argv) > 3 else "independent"
    mi.set_variant("llvm_ad_spectral")
    cache = os.path.join(ROOT, "target", "bench-reference", "mitsuba-%s-%d.npy" % (mi.__version__, ref_spp))
    with tempfile.TemporaryDirectory() as tmp:
        scene = mi.load_dict(scene_dict(tmp))
        if os.path.exists(cache):
            ref = np.load(cache)
        else:
            # In passes of 256 spp: one wavefront of 256x256x4096 lanes would not fit in memory.
            passes = max(1, ref_spp // 256)
            ref = sum(np.array(mi.render(scene, spp=ref_spp // passes, seed=1000003 + i)) for i in range(passes)) / passes
            os.makedirs(os.path.dirname(cache), exist_ok=True)
            np.save(cache + ".tmp.npy", ref)
            os.replace(cache + ".tmp.npy", cache)
        test = scene if sampler == "independent" else mi.load_dict(scene_dict(tmp, sampler))
        np.array(mi.render(test, spp=spp, seed=7))  # compile the kernel for this spp
        start = time.perf_counter()
        img = np.array(mi.render(test, spp=spp, seed=1))
        seconds = time.perf_counter() - start
    unit, issue = (rel_mse(img, ref, m) / (1 + spp / ref_spp) for m in (1.0, 0.123))
    paths = 256 * 256 * spp
    print("| Mitsuba %s llvm_ad_spectral, %s | %d | %.2f | %.2f | - | - | %.3e | %.4f | %.3e | %.4f | - |" % (mi.__version__, sampler, spp, seconds, paths / seconds / 1e6, unit, unit * seconds, issue, issue * seconds))


if __name__ == "__main__":
    main()
