"""Mitsuba 3 (llvm_ad_spectral) on the scene of experiments/cornell_box.yaml, for a
side-by-side timing with `cargo bench --bench render` (issue 4).

Same geometry (data/cornell_box/cornell_box.obj, mm -> m, the lamp 0.1 mm below the
ceiling), the measured reflectances and lamp spectrum, 256x256, 39.3077 deg, path tracer
with max depth 8 (path segments) and Russian roulette from depth 5. relMSE is computed as in
benches/render.rs: mean over pixels and RGB of (x - r)^2 / (r^2 + 1e-4), both images scaled
so the reference's mean is 1, the reference's own noise subtracted.

Needs `pip install mitsuba` and Debian's libllvm19. Usage:
    python3 bench/mitsuba_cornell.py [SPP] [REF_SPP]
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


def scene_dict(tmp):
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
            "sampler": {"type": "independent", "sample_count": 16},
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


def rel_mse(x, r):
    s = r.mean()
    x, r = x / s, r / s
    return float(np.mean((x - r) ** 2 / (r * r + 1e-4)))


def main():
    spp = int(sys.argv[1]) if len(sys.argv) > 1 else 16
    ref_spp = int(sys.argv[2]) if len(sys.argv) > 2 else 256
    mi.set_variant("llvm_ad_spectral")
    with tempfile.TemporaryDirectory() as tmp:
        scene = mi.load_dict(scene_dict(tmp))
        ref = np.array(mi.render(scene, spp=ref_spp, seed=1000003))
        np.array(mi.render(scene, spp=spp, seed=7))  # compile the kernel for this spp
        start = time.perf_counter()
        img = np.array(mi.render(scene, spp=spp, seed=1))
        seconds = time.perf_counter() - start
    measured = rel_mse(img, ref)
    corrected = measured / (1 + spp / ref_spp)
    paths = 256 * 256 * spp
    print("| Mitsuba %s llvm_ad_spectral | %d | %.2f | %.2f | - | - | %.3e | %.4f | - |" % (mi.__version__, spp, seconds, paths / seconds / 1e6, corrected, corrected * seconds))


if __name__ == "__main__":
    main()
