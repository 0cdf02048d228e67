#!/usr/bin/env python3
"""Merge a second, independent render of references into a reference set.

Lowers the references' Monte Carlo noise without rendering what is already there again:
render the same scenes with another `--seed` into another directory, e.g.

    python3 tools/reference/make_references.py --set holdout --kinds single \
        --spp-single 8192 --seed 7000 --threads 0 --out-dir /tmp/more
    python3 tools/reference/combine_references.py tests/references/holdout /tmp/more --kinds single

and each `<scene>_<kind>.exr` of the set becomes the spp-weighted mean of the two images,
`(spp_a a + spp_b b) / (spp_a + spp_b)`. Its `scenes.json` records the summed spp and
seconds, the mean radiance of the merged image, and its noise: the two renders are
independent, so each pixel's standard deviation is
`sqrt((w_a s_a)^2 + (w_b s_b)^2)` with `w = spp / (spp_a + spp_b)`, and the noise metric
(`sum |A - B| / sum (A + B)`, proportional to it) combines the same way from the two
renders' measured noise. The seeds must differ (make_references.py's passes use
`seed + k`; with 512 spp a pass, a first render of 4096 spp uses seeds 1000-1007): two
renders closer than half of what their noise allows are refused.
"""

import argparse
import json
import math
import os
import sys

import numpy as np
import OpenEXR


def load(path):
    return np.asarray(OpenEXR.File(path).channels()["RGB"].pixels, dtype=np.float64)


def save(path, img, template):
    header = OpenEXR.File(template).header()
    header = {k: header[k] for k in ("compression", "type", "lineOrder") if k in header}
    header["generatedBy"] = "tools/reference/combine_references.py (Mitsuba 3 renders)"
    OpenEXR.File(header, {"RGB": img.astype(np.float32)}).write(path)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("target", help="the reference set to update (its scenes.json and EXRs)")
    ap.add_argument("extra", help="a directory of the same scenes rendered with another seed")
    ap.add_argument("--kinds", default="single,multi", help="single, multi or both")
    args = ap.parse_args()
    kinds = [k.strip() for k in args.kinds.split(",") if k.strip()]
    with open(os.path.join(args.target, "scenes.json")) as f:
        doc = json.load(f)
    with open(os.path.join(args.extra, "scenes.json")) as f:
        extra = {s["name"]: s for s in json.load(f)["scenes"]}
    for s in doc["scenes"]:
        e = extra.get(s["name"])
        for kind in kinds:
            if e is None or f"spp_{kind}" not in e:
                continue
            a_path = os.path.join(args.target, f"{s['name']}_{kind}.exr")
            b_path = os.path.join(args.extra, f"{s['name']}_{kind}.exr")
            if not os.path.exists(b_path):
                continue
            spp_a, spp_b = s[f"spp_{kind}"], e[f"spp_{kind}"]
            wa, wb = spp_a / (spp_a + spp_b), spp_b / (spp_a + spp_b)
            a, b = load(a_path), load(b_path)
            if a.shape != b.shape:
                sys.exit(f"{s['name']} {kind}: sizes differ ({a.shape} and {b.shape})")
            img = wa * a + wb * b
            na, nb = s[f"noise_{kind}"], e[f"noise_{kind}"]
            noise = math.hypot(wa * na, wb * nb)
            # How far apart the two renders are, against what their noise allows: for
            # independent renders of one scene, sum|a - b| / sum(a + b) is about
            # hypot(na, nb) / 2 (each render's relative L1 error is its noise).
            diff = float(np.abs(a - b).sum() / (a + b).sum())
            if diff < 0.5 * math.hypot(na, nb) / 2:
                # Far closer than two independent renders can be: the same seed, or the same file.
                sys.exit(f"{s['name']} {kind}: the two renders differ by {diff:.4f}, under half of what "
                         f"independent renders would ({math.hypot(na, nb) / 2:.4f}); the same seed?")
            save(a_path, img, a_path)
            print(f"{s['name']} {kind}: {spp_a} + {spp_b} spp, noise {na:.4f} and {nb:.4f} -> {noise:.4f}; "
                  f"the two renders differ by {diff:.4f} (noise alone: about {math.hypot(na, nb) / 2:.4f})")
            s[f"spp_{kind}"] = spp_a + spp_b
            s[f"seconds_{kind}"] = round(s.get(f"seconds_{kind}", 0.0) + e.get(f"seconds_{kind}", 0.0), 1)
            s[f"noise_{kind}"] = round(noise, 5)
            s[f"mean_{kind}"] = round(float(img.mean()), 6)
            if "mean_single" in s and "mean_multi" in s:
                s["ratio_multi_over_single"] = round(s["mean_multi"] / s["mean_single"], 4)
    with open(os.path.join(args.target, "scenes.json"), "w") as f:
        json.dump(doc, f, indent=2)
        f.write("\n")


if __name__ == "__main__":
    main()
