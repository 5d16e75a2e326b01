"""Per-object, per-channel agreement of a photomatch Cornell render with Mitsuba 3
(issue 16): does the render's spectral representation reproduce the colours an independent
spectral renderer computes on the same scene?

Mitsuba (llvm_ad_spectral, hero wavelengths over its full range, continuous spectra) renders
the scene of experiments/cornell_box.yaml (built by mitsuba_cornell.py's `scene_dict`) in
CIE XYZ at REF_SPP samples per pixel. The photomatch render's EXR gives its `xyz` layer
(cd/m^2) and `object` layer; the render is found through the experiment's report
(reports/cornell_box/summary.json names the render stage's cached outputs). For each object (the light left out; only pixels the object
covers entirely), the mean X, Y, Z of both are compared:

    ratio = photomatch / (K_m * CIE_Y_integral * mitsuba)

since photomatch's XYZ is K_m = 683 lm/W times the integral of L xbar, and Mitsuba's is that
integral divided by the integral of ybar (106.856895 nm): both take the lamp's table as
W m^-2 sr^-1 nm^-1, so 1.000 is agreement in absolute terms. The standard error of each
mean (from photomatch's `sigma` layer and Mitsuba's pass-to-pass spread) is printed beside
it, so a difference is read against the noise of both.

Needs `pip install mitsuba numpy OpenEXR` (Mitsuba's Bitmap reads one part of a multi-part EXR) and Debian's libllvm19. Usage:
    python3 bench/mitsuba_channels.py [SUMMARY_JSON] [REF_SPP] [CACHE_DIR]
(defaults: reports/cornell_box/summary.json, 4096, cache)
"""
import json
import os
import sys
import tempfile

import mitsuba as mi
import numpy as np
import OpenEXR

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")

K_M = 683.0
CIE_Y_INTEGRAL = 106.856895


def render_outputs(summary, cache):
    """The render stage's EXR path and its objects (id -> name, the light left out)."""
    stages = [st for st in json.load(open(summary))["stages"] if st["kind"] == "render"]
    if len(stages) != 1:
        raise SystemExit("%s: %d render stages; give the summary of an experiment with one (make run writes reports/cornell_box/summary.json)" % (summary, len(stages)))
    out = {name: os.path.join(cache, path) for name, path in stages[0]["outputs"].items()}
    table = json.load(open(out["objects.json"]))["objects"]
    return out["render.exr"], {o["id"]: o["name"] for o in table if o["name"] != "light"}


def layer(exr, part, channels):
    """Channels of one part (layer) of the render's multi-part EXR as an H x W x n array."""
    for p in exr.parts:
        if p.name() == part:
            return np.stack([np.asarray(p.channels[c].pixels, dtype=np.float64) for c in channels], axis=-1)
    raise SystemExit("no layer %r in the render EXR (a photomatch render has camera, xyz, sigma, object)" % part)


def mitsuba_xyz(width, height, ref_spp):
    """Mitsuba's XYZ image at ref_spp, in passes of 256 spp (one wavefront of all the
    samples would not fit in memory), and the standard error of its mean per pixel."""
    mi.set_variant("llvm_ad_spectral")
    import mitsuba_cornell

    with tempfile.TemporaryDirectory() as tmp:
        d = mitsuba_cornell.scene_dict(tmp)
        d["sensor"]["film"].update({"width": width, "height": height, "pixel_format": "xyz"})
        scene = mi.load_dict(d)
        passes = max(2, ref_spp // 256)
        images = np.stack([np.array(mi.render(scene, spp=ref_spp // passes, seed=7919 * (i + 1)), dtype=np.float64) for i in range(passes)])
    return images.mean(axis=0), images.std(axis=0, ddof=1) / np.sqrt(passes)


def main():
    summary = sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "reports", "cornell_box", "summary.json")
    ref_spp = int(sys.argv[2]) if len(sys.argv) > 2 else 4096
    exr, names = render_outputs(summary, sys.argv[3] if len(sys.argv) > 3 else os.path.join(ROOT, "cache"))
    ours = OpenEXR.File(exr)
    xyz, obj = layer(ours, "xyz", ["X", "Y", "Z"]), layer(ours, "object", ["id", "coverage"])
    sigma_y = layer(ours, "sigma", ["Y"])[..., 0]
    height, width = xyz.shape[:2]
    theirs, theirs_se = mitsuba_xyz(width, height, ref_spp)
    theirs, theirs_se = theirs * K_M * CIE_Y_INTEGRAL, theirs_se * K_M * CIE_Y_INTEGRAL
    spp_note = "photomatch render of %s, Mitsuba %s at %d spp" % (summary, mi.__version__, ref_spp)
    print("| object | pixels | X ratio | Y ratio | Z ratio | ± (2 s.e., both) |")
    print("|---|---|---|---|---|---|")
    worst = 0.0
    for oid, name in names.items():
        inside = (np.abs(obj[..., 0] - oid) < 0.5) & (obj[..., 1] > 0.999)
        n = int(inside.sum())
        if n == 0:
            continue
        a, b = xyz[inside].mean(axis=0), theirs[inside].mean(axis=0)
        # The sigma layer's Y is the standard error of the pixel's luminance; use Y's
        # relative error for X and Z as well (the same paths carry all three).
        rel_se_ours = np.sqrt(np.sum((sigma_y[inside] / np.maximum(xyz[inside][:, 1], 1e-30)) ** 2)) / n
        rel_se_theirs = np.sqrt(np.sum(theirs_se[inside] ** 2, axis=0)) / n / np.maximum(b, 1e-30)
        ratio = a / b
        worst = max(worst, float(np.max(np.abs(ratio - 1.0))))
        band = 2.0 * np.sqrt(rel_se_ours**2 + rel_se_theirs**2)
        print("| %s | %d | %.4f | %.4f | %.4f | %.4f |" % (name, n, ratio[0], ratio[1], ratio[2], float(np.max(band))))
    print("\nworst |ratio - 1| = %.4f (%s)" % (worst, spp_note))


if __name__ == "__main__":
    main()
