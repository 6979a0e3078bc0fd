"""Measure the annotator on synthetic scenes with known categories (issue 5).

For every image: one ground-truth positive is drawn on the model-sized crop (the checkpoint-free
equivalent of a perfect generator), extracted, mapped back, routed automatically, translated
(regular objects only, or always / never for the comparison) and refined to the median size. Reports
routing accuracy per category (regular -> translate, irregular and hollow -> keep) and the
rectangle-metric accuracy per category with and without translation, beside the geometric baseline.

Run: python benchmarks/measure_annotator.py [--scenes DIR | --count 300] [--camera cornell]
"""

import argparse
import tempfile

import numpy as np

from pix2grasp.annotator.extraction import extract_pose
from pix2grasp.annotator.routing import refine, route, translate_to_centroid
from pix2grasp.datasets import CornellDataset, evaluate_rectangles
from pix2grasp.datasets.geometry import corners_to_params, params_to_corners
from pix2grasp.datasets.objects import geometric_grasp, object_mask, object_shape
from pix2grasp.datasets.drawing import draw_rectangles
from pix2grasp.generators.pix2pix.pairs import crop_for


def measure(root, size=256, crop_size=300, seed=0):
    rng = np.random.default_rng(seed)
    samples = list(CornellDataset(root))
    h_med = float(np.median(np.concatenate([corners_to_params(s.positives)[:, 3] for s in samples])))
    w_med = float(np.median(np.concatenate([corners_to_params(s.positives)[:, 4] for s in samples])))
    preds = {k: [] for k in ("extracted", "auto", "always", "never", "baseline")}
    gt, gt_ids, cats, routes = [], [], {}, []
    for s in samples:
        img = s.read_image()
        cat = s.extra.get("category", "?")
        cats[s.image_id] = cat
        gt.append(s.positives)
        gt_ids += [s.image_id] * len(s.positives)
        crop = crop_for(img, "object", crop_size, size)
        k = int(rng.integers(len(s.positives)))
        a = crop.apply(img)
        e = extract_pose(draw_rectangles(a, crop.to_crop(s.positives[k : k + 1])), a)
        mask = object_mask(img, point=s.positives[k].mean(axis=0))
        shape = object_shape(mask)
        kind, _ = route(shape)
        routes.append((cat, kind))
        if shape is not None:
            preds["baseline"].append((s.image_id, params_to_corners(geometric_grasp(shape, h=h_med))))
        if not e.ok:
            continue
        p = corners_to_params(crop.to_source(e.corners[None]))
        preds["extracted"].append((s.image_id, params_to_corners(p)))
        moved = translate_to_centroid(p, shape.centroid) if shape is not None else p
        for name, q in (("auto", moved if kind == "regular" else p), ("always", moved), ("never", p)):
            preds[name].append((s.image_id, params_to_corners(refine(q, "fixed", h=h_med, w=w_med))))
    gt = np.concatenate(gt)
    print(f"{len(samples)} images; median h {h_med:.1f} px, w {w_med:.1f} px (fixed refinement)")
    print("routing accuracy (regular -> translate, irregular/hollow -> keep):")
    for c in sorted({c for c, _ in routes}):
        r = [kind for cc, kind in routes if cc == c]
        want = "regular" if c == "regular" else "irregular"
        print(f"  {c:10s} {np.mean([k == want for k in r]):6.1%} of {len(r)}")
    print("rectangle-metric accuracy per category:")
    header = "  " + f"{'':10s}" + "".join(f"{k:>11s}" for k in preds)
    print(header)
    per = {}
    for name, p in preds.items():
        ids = [i for i, _ in p]
        corners = np.concatenate([c for _, c in p]) if p else np.zeros((0, 4, 2))
        r = evaluate_rectangles(corners, ids, np.zeros(len(ids), int), gt, gt_ids)
        per[name] = r.breakdown(cats)
        per[name]["all"] = {"accuracy": r.accuracy, "images": r.images}
    for c in sorted(per["auto"]):
        print("  " + f"{c:10s}" + "".join(f"{per[k].get(c, {}).get('accuracy', float('nan')):11.1%}" for k in preds))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenes", default=None)
    ap.add_argument("--count", type=int, default=300)
    ap.add_argument("--camera", default="cornell")
    args = ap.parse_args()
    if args.scenes:
        measure(args.scenes)
        return
    from pix2grasp.generators.scenes.render import generate_scenes

    with tempfile.TemporaryDirectory() as d:
        generate_scenes(d, args.count, seed=5, camera=args.camera, workers=2, progress=False)
        measure(d)


if __name__ == "__main__":
    main()
