"""Measured validity of a synthetic scene dataset's ground truth.

For every positive rectangle: the segment between the midpoints of its two
plate edges (p1p2 and p3p0) must cross the object (the mask), and both
midpoints must lie on the table (the depth map there matches the table
plane). For boxes, every positive's closing direction on the table plane
must be within a tolerance of one of the box's side-face normals.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from ...datasets.cameras import CameraSetup
from ...datasets.images import read_depth
from .grasps import box_face_angle_error

__all__ = ["validate_scenes"]


def _sample(img, pts):
    h, w = img.shape[:2]
    xi = np.clip(np.floor(pts[..., 0]).astype(int), 0, w - 1)
    yi = np.clip(np.floor(pts[..., 1]).astype(int), 0, h - 1)
    inside = (pts[..., 0] >= 0) & (pts[..., 0] < w) & (pts[..., 1] >= 0) & (pts[..., 1] < h)
    return img[yi, xi], inside


def validate_scenes(root, table_tolerance: float = 0.003, box_tolerance_deg: float = 5.0) -> dict:
    """Check the positives of a scene dataset written by :func:`~.scenes.generate_scenes`.

    Parameters
    ----------
    root : str or Path
    table_tolerance : float
        A midpoint is on the table when its depth is within this of the table plane's, m.
    box_tolerance_deg : float

    Returns
    -------
    report : dict
        ``positives``, ``crosses_object``, ``midpoints_on_table``, ``valid`` (both),
        as shares; ``by_category``; ``box_positives``, ``box_aligned`` (share),
        ``box_max_error_deg``; ``positives_per_image`` (min, max).
    """
    root = Path(root)
    setup = CameraSetup.from_json(root / "camera.json")
    crosses, on_table, cats, box_err, per_image = [], [], [], [], []
    for meta in sorted((root / ".meta").glob("*.json")):
        r = json.loads(meta.read_text())
        pos = np.asarray(r["positives"], dtype=float).reshape(-1, 4, 2)
        per_image.append(len(pos))
        folder = Path(r["image"]).parent
        mask = cv2.imread(str(root / folder / f"{r['image_id']}mask.png"), cv2.IMREAD_GRAYSCALE) > 127
        depth = read_depth(root / folder / f"{r['image_id']}d.tiff")
        m1 = (pos[:, 1] + pos[:, 2]) / 2
        m2 = (pos[:, 3] + pos[:, 0]) / 2
        t = np.linspace(0, 1, 64)[None, :, None]
        seg = m1[:, None] + t * (m2 - m1)[:, None]
        hit, _ = _sample(mask, seg)
        crosses.append(hit.any(axis=1))
        ok = np.ones(len(pos), dtype=bool)
        for m in (m1, m2):
            d, inside = _sample(depth, m)
            plane = setup.table_depth(m[:, 0], m[:, 1])
            ok &= inside & (np.abs(d - plane) < table_tolerance)
        on_table.append(ok)
        cats += [r["category"]] * len(pos)
        if r.get("face_normals"):
            normals = np.asarray(r["face_normals"], dtype=float)[:, :2]
            ang_n = np.arctan2(normals[:, 1], normals[:, 0])
            th = np.asarray(r["positives_table"], dtype=float)[:, 2]
            box_err.append(np.degrees(box_face_angle_error(th, ang_n)))
    crosses = np.concatenate(crosses)
    on_table = np.concatenate(on_table)
    cats = np.array(cats)
    valid = crosses & on_table
    box_err = np.concatenate(box_err) if box_err else np.zeros(0)
    by_cat = {}
    for c in np.unique(cats):
        s = cats == c
        by_cat[str(c)] = {"positives": int(s.sum()), "crosses_object": float(crosses[s].mean()),
                          "midpoints_on_table": float(on_table[s].mean()), "valid": float(valid[s].mean())}
    return {
        "images": len(per_image),
        "positives": int(len(valid)),
        "crosses_object": float(crosses.mean()),
        "midpoints_on_table": float(on_table.mean()),
        "valid": float(valid.mean()),
        "by_category": by_cat,
        "box_positives": int(len(box_err)),
        "box_aligned": float((box_err <= box_tolerance_deg).mean()) if len(box_err) else None,
        "box_max_error_deg": float(box_err.max()) if len(box_err) else None,
        "positives_per_image": [int(min(per_image)), int(max(per_image))] if per_image else None,
    }
