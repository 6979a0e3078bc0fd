"""Drawing grasp rectangles onto images, and contact sheets of drawn samples.

Review pictures (:func:`review_tile`, ``pix2grasp evaluate --sheet``) draw each rectangle in one
colour: the ground truth thin green, a scored label thick blue where it is right and red where it
is wrong.

Paired Pix2Pix targets use these colours: opening edges (p0->p1,
p2->p3) yellow, plate edges (p1->p2, p3->p0) green, drawn after cropping and
resizing so that lines stay crisp. Colours and thickness are parameters and
are stored with a trained model so extraction uses the same ones.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

__all__ = ["RectangleStyle", "DEFAULT_STYLE", "draw_rectangles", "fill_rectangles", "contact_sheet", "review_tile",
           "TRUTH_COLOR", "RIGHT_COLOR", "WRONG_COLOR"]


@dataclass(frozen=True)
class RectangleStyle:
    """How rectangles are drawn.

    Attributes
    ----------
    opening_color, plate_color : tuple of int
        RGB of the opening edges and of the plate (jaw) edges.
    thickness : int
        Line width, px.
    """

    opening_color: tuple = (255, 255, 0)
    plate_color: tuple = (0, 255, 0)
    thickness: int = 2

    def to_dict(self) -> dict:
        return {"opening_color": list(self.opening_color), "plate_color": list(self.plate_color),
                "thickness": int(self.thickness)}

    @classmethod
    def from_dict(cls, d: dict) -> "RectangleStyle":
        return cls(tuple(d["opening_color"]), tuple(d["plate_color"]), int(d["thickness"]))


DEFAULT_STYLE = RectangleStyle()


def draw_rectangles(image: np.ndarray, corners, style: RectangleStyle = DEFAULT_STYLE,
                    antialias: bool = False) -> np.ndarray:
    """Draw rectangles on a copy of an RGB image.

    Parameters
    ----------
    image : ndarray, shape (H, W, 3), uint8
    corners : array_like, shape (N, 4, 2)
        Cornell corner order, pixel-corner coordinates.
    style : RectangleStyle
    antialias : bool
        Smooth lines (for pictures); off for training targets, whose colours
        must stay exact.

    Returns
    -------
    drawn : ndarray, shape (H, W, 3), uint8

    Examples
    --------
    >>> img = np.zeros((64, 64, 3), np.uint8)
    >>> out = draw_rectangles(img, [[[10, 10], [50, 10], [50, 30], [10, 30]]])
    >>> out[10, 30].tolist(), out[20, 50].tolist()
    ([255, 255, 0], [0, 255, 0])
    """
    out = np.ascontiguousarray(image.copy())
    pts = _cv2_points(corners)
    line_type = cv2.LINE_AA if antialias else cv2.LINE_8
    for p in pts:
        for a, b, color in ((1, 2, style.plate_color), (3, 0, style.plate_color),
                            (0, 1, style.opening_color), (2, 3, style.opening_color)):
            cv2.line(out, tuple(int(v) for v in p[a]), tuple(int(v) for v in p[b]), tuple(int(v) for v in color),
                     style.thickness, line_type, _SHIFT)
    return out


def fill_rectangles(shape, corners) -> np.ndarray:
    """The region the rectangles cover, rasterised as :func:`draw_rectangles` draws their outlines.

    Parameters
    ----------
    shape : tuple of int
        (H, W) of the image.
    corners : array_like, shape (N, 4, 2)
        Cornell corner order, pixel-corner coordinates.

    Returns
    -------
    region : ndarray, shape (H, W), uint8
        1 inside any rectangle (edges included), 0 elsewhere.

    Examples
    --------
    >>> int(fill_rectangles((8, 8), [[[2, 2], [6, 2], [6, 5], [2, 5]]]).sum())  # the 5 x 4 pixels the lines touch
    20
    """
    region = np.zeros(shape[:2], np.uint8)
    for p in _cv2_points(corners):
        cv2.fillConvexPoly(region, p, 1, cv2.LINE_8, _SHIFT)
    return region


_SHIFT = 4  # sub-pixel endpoints: cv2 takes fixed-point coordinates with this many fractional bits


def _cv2_points(corners) -> np.ndarray:
    """Pixel-corner coordinates (N, 4, 2) as OpenCV's fixed-point pixel-centre ones, int32."""
    c = np.asarray(corners, dtype=np.float64).reshape(-1, 4, 2)
    return np.round((c - 0.5) * (1 << _SHIFT)).astype(np.int32)


def contact_sheet(images, columns: int = 4, captions=None, tile: int = 256) -> np.ndarray:
    """Tile images (each resized to ``tile`` px wide) into one RGB sheet, with optional captions."""
    tiles = []
    for k, img in enumerate(images):
        h, w = img.shape[:2]
        t = cv2.resize(img, (tile, int(round(h * tile / w))), interpolation=cv2.INTER_AREA)
        if captions is not None:
            cv2.putText(t, str(captions[k]), (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 2, cv2.LINE_AA)
            cv2.putText(t, str(captions[k]), (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (255, 255, 255), 1, cv2.LINE_AA)
        tiles.append(t)
    if not tiles:
        raise ValueError("no images for the contact sheet")
    th = max(t.shape[0] for t in tiles)
    tiles = [np.pad(t, ((0, th - t.shape[0]), (0, 0), (0, 0)), constant_values=255) for t in tiles]
    rows = []
    for i in range(0, len(tiles), columns):
        row = tiles[i : i + columns]
        row += [np.full_like(tiles[0], 255)] * (columns - len(row))
        rows.append(np.concatenate(row, axis=1))
    return np.concatenate(rows, axis=0)


#: Colours of review pictures (:func:`review_tile`), RGB: the ground truth, a right label, a wrong one.
TRUTH_COLOR = (0, 200, 0)
RIGHT_COLOR = (30, 110, 255)
WRONG_COLOR = (255, 40, 40)


def review_tile(image: np.ndarray, truth, predicted, right: bool, tile: int = 256, margin: float = 0.5,
                min_side: float = 120.0) -> np.ndarray:
    """A square view of one scored image: its ground truth and its labels, zoomed on them.

    Parameters
    ----------
    image : ndarray, shape (H, W, 3), uint8
    truth : array_like, shape (N, 4, 2)
        Ground-truth rectangles, Cornell corner order, pixel-corner coordinates (px).
    predicted : array_like, shape (M, 4, 2)
        The labels that were scored (the top k), same convention; M may be 0.
    right : bool
        The metric's verdict: the labels are drawn blue if right, red if wrong.
    tile : int
        Side of the returned tile, px.
    margin : float
        Context around the rectangles' bounding square, as a share of its side.
    min_side : float
        The smallest window taken from the image, px, so that a small object keeps its surroundings.

    Returns
    -------
    tile : ndarray, shape (tile, tile, 3), uint8
        The window (padded with grey past the image's border) resized to ``tile``, with the ground
        truth drawn 1 px green and the labels 2 px, after resizing so that lines stay crisp.

    Examples
    --------
    >>> img = np.full((100, 100, 3), 255, np.uint8)
    >>> box = [[[40, 40], [60, 40], [60, 50], [40, 50]]]
    >>> t = review_tile(img, box, box, right=False, tile=64)
    >>> t.shape, bool((t == WRONG_COLOR).all(axis=-1).any())
    ((64, 64, 3), True)
    """
    truth = np.asarray(truth, dtype=np.float64).reshape(-1, 4, 2)
    predicted = np.asarray(predicted, dtype=np.float64).reshape(-1, 4, 2)
    points = np.concatenate([truth, predicted]).reshape(-1, 2)
    points = points[np.isfinite(points).all(axis=1)]
    h, w = image.shape[:2]
    if len(points):
        lo, hi = points.min(axis=0), points.max(axis=0)
        centre, side = (lo + hi) / 2, max(float((hi - lo).max()) * (1 + 2 * margin), min_side)
    else:
        centre, side = np.array([w / 2, h / 2]), float(max(h, w))
    scale = tile / side
    # Pixel-corner coordinates: the window's corner maps to 0, and every source pixel to `scale` tile pixels.
    shift = tile / 2 - centre * scale
    view = cv2.warpAffine(np.ascontiguousarray(image), np.array([[scale, 0, shift[0] - 0.5 + 0.5 * scale],
                                                                 [0, scale, shift[1] - 0.5 + 0.5 * scale]]),
                          (tile, tile), flags=cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR,
                          borderMode=cv2.BORDER_CONSTANT, borderValue=(128, 128, 128))
    finite = np.isfinite(truth).all(axis=(1, 2))
    out = draw_rectangles(view, truth[finite] * scale + shift, RectangleStyle(TRUTH_COLOR, TRUTH_COLOR, 1),
                          antialias=True)
    color = RIGHT_COLOR if right else WRONG_COLOR
    return draw_rectangles(out, predicted * scale + shift, RectangleStyle(color, color, 2), antialias=True)
