"""Synthetic Cornell-style scenes: pybullet renders of one object on a table, with exact labels.

``generate_scenes`` writes a Cornell-format dataset (``01/pcd0100r.png``,
``cpos.txt``, ``cneg.txt``, ``d.tiff`` depth in metres, and
``pcd0100mask.png``), ``objects.parquet``, ``labels.parquet`` and
``camera.json``. Each image is a function of ``(seed, index)`` only, so the
same seed gives the same files with any number of workers, and a rerun
skips finished images; ``scenes.json`` records the seed and the scene
options, and a rerun with others is refused.

Cameras:

* ``cornell`` - roughly top-down, 640x480, 0.5 m above a white table, so
  objects are 60-200 px across as in Cornell;
* ``anukul`` - the paper's set-up: RealSense D435 intrinsics at 640x480,
  0.50 m above the table, pitched 45 deg down at a 40 cm x 40 cm workspace
  inside the Baxter left arm's top-down reach. Its world frame is the
  Baxter base frame (the URDF's ``base`` link), so calibration can be
  checked against the exact camera pose in ``camera.json``.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from ...datasets.cameras import CAMERAS, LABEL_LEVEL, WORKSPACE, CameraSetup, camera_setup
from ...datasets.cornell import GraspSample, write_cornell_sample, write_object_ids
from ...datasets.files import atomic_path, claim_folder, write_text_atomic
from ...datasets.images import read_rgb, write_depth, write_rgb
from ...datasets.tables import part_path, samples_to_table, take_shard, write_table
from ...datasets.trees import cornell_image_path
from ...datasets.gripper import BAXTER_GRIPPER, Gripper
from .grasps import grasps_from_mask
from .look import LOOKS, photo_look
from .objects import CATEGORIES, build_object, draw_object, mesh_sources

__all__ = ["CAMERAS", "camera_setup", "SceneRenderer", "generate_scenes", "image_name", "WORKSPACE"]

def image_name(index: int) -> tuple[str, str]:
    """Cornell naming: image 0 is ``01/pcd0100r.png``; folders of 100 as in Cornell."""
    image_id = f"pcd{100 + index:04d}"
    return cornell_image_path(image_id).split("/")[0], image_id


def _gl_matrices(setup: CameraSetup, near=0.05, far=3.0):
    """pybullet (OpenGL, column-major) view and projection matrices of an OpenCV camera."""
    K = setup.intrinsics
    T_gl = setup.T_world_camera @ np.diag([1.0, -1.0, -1.0, 1.0])
    view = np.linalg.inv(T_gl)
    W, H = K.width, K.height
    proj = np.array([
        [2 * K.fx / W, 0, 1 - 2 * K.cx / W, 0],
        [0, 2 * K.fy / H, 2 * K.cy / H - 1, 0],
        [0, 0, -(far + near) / (far - near), -2 * far * near / (far - near)],
        [0, 0, -1, 0],
    ])
    return view.T.flatten().tolist(), proj.T.flatten().tolist(), near, far


@dataclass
class SceneConfig:
    camera: str = "cornell"
    categories: tuple = CATEGORIES
    gripper: Gripper = BAXTER_GRIPPER
    max_redraws: int = 20
    look: str = "plain"


class SceneRenderer:
    """One pybullet world that renders scenes one after another (one per worker process).

    Parameters
    ----------
    config : SceneConfig
    seed : int
        The dataset seed: textures and every scene derive from it.
    """

    def __init__(self, config: SceneConfig, seed: int):
        from ...datasets.native import quiet_native_output

        with quiet_native_output():
            import pybullet as p

            self.p = p
            self.client = p.connect(p.DIRECT)
        self.config = config
        self.seed = seed
        self.setup = camera_setup(config.camera)
        self.view, self.proj, self.near, self.far = _gl_matrices(self.setup)
        self.meshes = mesh_sources() if "irregular" in config.categories else []
        self.textures = _table_textures(seed)

    def close(self):
        self.p.disconnect(self.client)

    def _world(self, rng) -> None:
        """A fresh world: gravity and the textured table."""
        p, c = self.p, self.client
        p.resetSimulation(physicsClientId=c)
        p.setGravity(0, 0, -9.81, physicsClientId=c)
        z = self.setup.table_height
        centre = self._table_centre()
        half = [0.6, 0.6, 0.05]
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=c)
        tone = rng.uniform(0.82, 0.95)
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=[tone, tone, tone * rng.uniform(0.97, 1.0), 1],
                                  physicsClientId=c)
        table = p.createMultiBody(0, col, vis, [centre[0], centre[1], z - half[2]], physicsClientId=c)
        k = int(rng.integers(len(self.textures)))
        tex = p.loadTexture(self.textures[k], physicsClientId=c)
        p.changeVisualShape(table, -1, textureUniqueId=tex, physicsClientId=c)
        p.changeDynamics(table, -1, lateralFriction=0.8, physicsClientId=c)

    def _table_centre(self):
        return WORKSPACE["centre"] if self.config.camera == "anukul" else (0.0, 0.0)

    def _place(self, rng):
        if self.config.camera == "anukul":
            cx, cy = WORKSPACE["centre"]
            r = WORKSPACE["side"] / 2 - 0.06  # keep the object inside the workspace with a margin
            return [cx + rng.uniform(-r, r), cy + rng.uniform(-r, r), WORKSPACE["table_height"]]
        return [rng.uniform(-0.06, 0.06), rng.uniform(-0.05, 0.05), 0.0]

    def render(self, index: int):
        """Render image ``index``: returns (sample dict, number of re-draws).

        The scene is re-drawn with a derived seed when the object leaves the
        table or the view, or yields fewer than 2 positive grasps.
        """
        for attempt in range(self.config.max_redraws + 1):
            rng = np.random.default_rng([self.seed, index, attempt])
            out = self._try(rng)
            if out is not None:
                return out, attempt
        raise RuntimeError(f"image {index}: no valid scene after {self.config.max_redraws} re-draws")

    def _try(self, rng):
        p, c = self.p, self.client
        self._world(rng)
        category = str(rng.choice(self.config.categories))
        spec = draw_object(category, rng, self.meshes)
        pos = self._place(rng)
        body, meta = build_object(p, spec, pos, c, rng)
        for step in range(480):  # at most 2 s at 240 Hz
            p.stepSimulation(physicsClientId=c)
            if step > 30 and step % 10 == 0:
                v, w = p.getBaseVelocity(body, physicsClientId=c)
                if np.linalg.norm(v) < 2e-3 and np.linalg.norm(w) < 2e-2:
                    break
        position, orientation = p.getBasePositionAndOrientation(body, physicsClientId=c)
        tc = self._table_centre()
        if position[2] < self.setup.table_height - 0.01 or max(abs(position[0] - tc[0]), abs(position[1] - tc[1])) > 0.55:
            return None  # fell off the table
        K = self.setup.intrinsics
        light = [rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(1.5, 3.0)]
        _, _, rgba, depth_buf, seg = p.getCameraImage(
            K.width, K.height, self.view, self.proj, renderer=p.ER_TINY_RENDERER, shadow=1,
            lightDirection=light, lightColor=[rng.uniform(0.9, 1.0)] * 3, lightDistance=2.0,
            lightAmbientCoeff=rng.uniform(0.5, 0.7), lightDiffuseCoeff=rng.uniform(0.3, 0.45),
            lightSpecularCoeff=rng.uniform(0.0, 0.1), physicsClientId=c)
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(K.height, K.width, 4)[..., :3]
        d = np.asarray(depth_buf, dtype=np.float64).reshape(K.height, K.width)
        depth = (self.far * self.near / (self.far - (self.far - self.near) * d)).astype(np.float32)
        mask = np.asarray(seg).reshape(K.height, K.width) == body
        area = int(mask.sum())
        if area < 200 or mask[0].any() or mask[-1].any() or mask[:, 0].any() or mask[:, -1].any():
            return None  # out of view or too small
        rgb = _sensor_noise(rgb, rng)
        ys, xs = np.nonzero(mask)
        world = self.setup.pixels_to_world(xs + 0.5, ys + 0.5, depth[ys, xs])
        # Close gaps up to 1.5 camera pixels wide at the object's distance.
        top = footprint(world, self.setup.table_height,
                        gap=1.5 * float(np.median(depth[ys, xs])) / self.setup.intrinsics.fx)
        if top is None:
            return None
        labels = grasps_from_mask(top.mask, 1.0 / top.resolution, self.config.gripper, rng)
        if len(labels.positives) < 2:
            return None
        level = LABEL_LEVEL[self.config.camera]
        pos_img = self.setup.world_to_pixels(top.to_world(labels.positives, level))
        neg_img = self.setup.world_to_pixels(top.to_world(labels.negatives, level))
        R = np.array(p.getMatrixFromQuaternion(orientation)).reshape(3, 3)
        record = {
            "category": category,
            "source": spec.source,
            "colour": [float(v) for v in spec.colour],
            "scale": meta["scale"],
            "params": spec.params,
            "position": [float(v) for v in position],
            "orientation": [float(v) for v in orientation],
            "bbox": [int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1],
            "negative_reasons": labels.negative_reasons,
            # The grasps as computed on the table plane: x, y (m), theta (rad, world), h, w (m), and the
            # height where the jaws close (the object's mid-height), z.
            "positives_table": _table_params(labels.positive_params, top),
            "face_normals": _horizontal_axes(R) if spec.source == "primitive:box" else None,
        }
        if self.config.look == "photo":  # last, so that both looks draw the same labels
            rgb = photo_look(rgb, mask, rng)
        return {"rgb": rgb, "depth": depth, "mask": mask, "positives": pos_img, "negatives": neg_img,
                "record": record}


def _horizontal_axes(R) -> list:
    """The two local axes of a box closest to horizontal (its side-face normals), world frame."""
    axes = R.T  # rows: the box's local axes in the world
    return axes[np.argsort(np.abs(axes[:, 2]))[:2]].tolist()


@dataclass
class Footprint:
    """A top-down occupancy grid of an object on the table plane.

    ``mask[i, j]`` covers world ``x = x0 + j * resolution``, ``y = y0 + i * resolution``
    (pixel-corner convention); ``height`` is the object's height above the table, m.
    """

    mask: np.ndarray
    x0: float
    y0: float
    resolution: float
    table_height: float
    height: float

    def to_world(self, corners, level: float = 1.0) -> np.ndarray:
        """Grid corners (N, 4, 2) to world points (N, 4, 3) at ``level`` times the object's height.

        Image labels use the top (``level = 1``): drawn there, the rectangle frames
        the object as the camera sees it and its plates see the table beside it.
        """
        c = np.asarray(corners, dtype=np.float64).reshape(-1, 4, 2)
        x = self.x0 + c[..., 0] * self.resolution
        y = self.y0 + c[..., 1] * self.resolution
        return np.stack([x, y, np.full_like(x, self.table_height + level * self.height)], axis=-1)


def footprint(world_points, table_height: float, resolution: float = 0.001, margin: float = 0.05, gap: float = 0.002):
    """The top-down footprint of an object from its visible surface points.

    Every object pixel with depth is a 3-D point; dropped vertically onto the
    table plane they give the shape a top-down gripper meets, free of the
    camera's perspective (a 45-deg view foreshortens and shears the image
    silhouette). Small sampling gaps are closed; real holes stay.

    Parameters
    ----------
    world_points : ndarray, shape (P, 3)
        Object surface points, world frame, m.
    table_height : float
        z of the table top, m.
    resolution : float
        Grid cell, m.
    margin : float
        Free border around the object, m (room for the open jaws).
    gap : float
        Largest sampling gap to close, m (the camera's pixel footprint on the object).

    Returns
    -------
    Footprint or None
        None when there are no points.
    """
    import cv2

    pts = np.asarray(world_points, dtype=np.float64)
    if len(pts) == 0:
        return None
    x0 = pts[:, 0].min() - margin
    y0 = pts[:, 1].min() - margin
    nx = int(np.ceil((pts[:, 0].max() + margin - x0) / resolution))
    ny = int(np.ceil((pts[:, 1].max() + margin - y0) / resolution))
    grid = np.zeros((ny, nx), np.uint8)
    ix = np.clip(((pts[:, 0] - x0) / resolution).astype(int), 0, nx - 1)
    iy = np.clip(((pts[:, 1] - y0) / resolution).astype(int), 0, ny - 1)
    grid[iy, ix] = 1
    k = 2 * int(np.ceil(gap / resolution)) + 1
    grid = cv2.morphologyEx(grid, cv2.MORPH_CLOSE, np.ones((k, k), np.uint8))
    height = float(np.percentile(pts[:, 2], 98) - table_height)
    return Footprint(grid.astype(bool), float(x0), float(y0), resolution, table_height, max(height, 0.0))


def _table_params(params, top: Footprint) -> list:
    """Grid rectangle params (N, 5) to table-plane params: x, y, theta, h, w in metres and rad, plus z."""
    p = np.asarray(params, dtype=np.float64).reshape(-1, 5)
    out = np.column_stack([top.x0 + p[:, 0] * top.resolution, top.y0 + p[:, 1] * top.resolution, p[:, 2],
                           p[:, 3] * top.resolution, p[:, 4] * top.resolution,
                           np.full(len(p), top.table_height + top.height / 2)])
    return out.tolist()


def _sensor_noise(rgb, rng):
    noise = rng.normal(0, 2.0, rgb.shape)
    return np.clip(rgb.astype(np.float64) + noise, 0, 255).astype(np.uint8)


def _table_textures(seed: int, n: int = 6, size: int = 256) -> list[str]:
    """Mild light-grey noise textures (files in a temp folder), the same for a given seed."""
    import tempfile

    import cv2

    folder = Path(tempfile.gettempdir()) / f"pix2grasp-textures-v2-{seed}"
    folder.mkdir(exist_ok=True)
    paths = []
    for k in range(n):
        path = folder / f"table{k}.png"
        if not path.exists():
            rng = np.random.default_rng([seed, 10_000 + k])
            base = cv2.GaussianBlur(rng.normal(0, 1, (size, size)), (0, 0), size / 16)
            base /= base.std() + 1e-9
            fine = cv2.GaussianBlur(rng.normal(0, 1, (size, size)), (0, 0), 1.0)
            tex = 238 + 5 * base + 2 * fine / (fine.std() + 1e-9)
            write_rgb(path, np.clip(np.repeat(tex[..., None], 3, axis=2), 0, 255).astype(np.uint8))
        paths.append(str(path))
    return paths


# ----------------------------------------------------------------------------- batch generation

_RENDERER: SceneRenderer | None = None


def _init_worker(config: SceneConfig, seed: int):
    global _RENDERER
    _RENDERER = SceneRenderer(config, seed)


def _write_sample(out: Path, index: int, sample: dict, redraws: int, seed: int) -> dict:
    import cv2

    folder, image_id = image_name(index)
    image_rel = f"{folder}/{image_id}r.png"
    write_rgb(out / image_rel, sample["rgb"])
    write_depth(out / folder / f"{image_id}d.tiff", sample["depth"])
    mask_path = out / folder / f"{image_id}mask.png"
    ok, buf = cv2.imencode(".png", sample["mask"].astype(np.uint8) * 255)
    with atomic_path(mask_path) as tmp:
        tmp.write_bytes(buf.tobytes())
    write_cornell_sample(out, image_rel, sample["positives"], sample["negatives"])
    record = dict(sample["record"])
    record.update({"index": index, "image_id": image_id, "image": image_rel, "object_id": f"obj{seed}_{index:06d}",
                   "redraws": redraws, "positives": np.asarray(sample["positives"]).tolist(),
                   "negatives": np.asarray(sample["negatives"]).tolist()})
    # The record is written last: its presence marks the image as finished (resume).
    write_text_atomic(out / ".meta" / f"{image_id}.json", json.dumps(record))
    return record


def _render_and_write(task):
    out, index, seed = task
    sample, redraws = _RENDERER.render(index)
    return _write_sample(Path(out), index, sample, redraws, seed)


def _check_args(out: Path, count: int, camera: str, categories) -> tuple:
    if count < 1:
        raise ValueError(f"--count must be at least 1, got {count}")
    if camera not in CAMERAS:
        raise ValueError(f"unknown camera {camera!r}; choose from {', '.join(CAMERAS)}")
    cats = tuple(c.strip() for c in categories) if not isinstance(categories, str) else \
        tuple(c.strip() for c in categories.split(","))
    bad = [c for c in cats if c not in CATEGORIES]
    if bad or not cats:
        raise ValueError(f"unknown categories {', '.join(bad) or '(none)'}; choose from {', '.join(CATEGORIES)}")
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as err:
        raise ValueError(f"{out}: cannot write here ({err.strerror or err})") from None
    return cats


def generate_scenes(
    out,
    count: int,
    *,
    seed: int = 0,
    camera: str = "cornell",
    categories=CATEGORIES,
    workers: int = 1,
    preview: bool = False,
    gripper: Gripper = BAXTER_GRIPPER,
    shard: tuple[int, int] = (0, 1),
    look: str = "plain",
    progress: bool = True,
) -> dict:
    """Render ``count`` labelled scenes into a Cornell-format dataset at ``out``.

    Parameters
    ----------
    out : str or Path
        Output folder (created).
    count : int
        Number of images.
    seed : int
        Same seed, same files (whatever ``workers``).
    camera : {'cornell', 'anukul'}
    categories : sequence of str or comma-separated str
        Any of ``regular``, ``irregular``, ``hollow``; drawn uniformly.
    workers : int
        Parallel processes (:func:`~pix2grasp.datasets.workers.map_in_processes`).
    preview : bool
        Also write ``preview.png``, a contact sheet of 16 samples with labels drawn.
    gripper : Gripper
        Stroke and jaw size for the ground truth.
    shard : (i, n)
        Render images ``i, i + n, ...`` of the ``count`` (for n machines writing
        into one ``out``); each image is the same whatever the split. Shard
        ``i`` of ``n > 1`` writes ``labels/`` and ``objects/`` table parts
        (read as one table by every pix2grasp reader) instead of
        ``labels.parquet``, ``objects.parquet`` and ``z.txt``.
    look : {'plain', 'photo'}
        ``photo``: the RGB made to look like a real Cornell photograph (warm white
        table lit unevenly, floor beyond the table's edge, dark and printed objects,
        blur, noise, JPEG; :func:`~.look.photo_look`), for pre-training before
        real photos. Depth, masks and labels are the same either way.
    progress : bool
        Show a progress bar.

    Returns
    -------
    summary : dict
        ``images``, ``rendered`` (this run), ``skipped`` (already there), ``redraws``,
        ``categories`` (count per category), ``positives``, ``negatives``,
        ``seconds``, ``images_per_second`` and the paths written.

    Raises
    ------
    ValueError
        Unknown camera or category, count below 1, or an unwritable folder, before any work.
    InputError
        ``out`` holds scenes of another seed or other options (``scenes.json``
        names each difference), before any work.
    """
    out = Path(out)
    cats = _check_args(out, count, camera, categories)
    mine = take_shard(range(count), shard)
    if look not in LOOKS:
        raise ValueError(f"look must be one of {', '.join(LOOKS)}, got {look!r}")
    config = SceneConfig(camera=camera, categories=cats, gripper=gripper, look=look)
    # Finished images are skipped: images of another seed, camera or look must not be mixed in. The count may grow.
    claim_folder(out / "scenes.json", {"seed": seed, **asdict(config)}, "scenes")
    camera_setup(camera).to_json(out / "camera.json")
    todo = [i for i in mine if not (out / ".meta" / f"{image_name(i)[1]}.json").is_file()]
    t0 = time.perf_counter()
    _render_all(out, todo, config, seed, workers, progress)
    seconds = time.perf_counter() - t0
    records = [json.loads((out / ".meta" / f"{image_name(i)[1]}.json").read_text()) for i in mine]
    summary = _write_tables(out, records, shard)
    summary.update({"rendered": len(todo), "skipped": len(mine) - len(todo), "seconds": seconds,
                    "images_per_second": len(todo) / seconds if todo and seconds > 0 else None})
    if preview:
        summary["preview"] = str(write_preview(out, records[:16], out / "preview.png"))
    return summary


def _render_all(out: Path, todo: list[int], config: SceneConfig, seed: int, workers: int, progress: bool) -> None:
    """Render and write images ``todo``, in this process or in ``workers`` processes."""
    from ...datasets.workers import map_in_processes

    tasks = [(str(out), i, seed) for i in todo]
    # Each image's record is written beside it: the order they finish in changes nothing.
    for _ in map_in_processes(_render_and_write, tasks, workers, "scenes", "img", progress=progress,
                              initializer=_init_worker, initargs=(config, seed), ordered=False):
        pass


def _write_tables(out: Path, records: list[dict], shard: tuple[int, int]) -> dict:
    import pyarrow as pa

    samples = [
        GraspSample(r["image_id"], r["image"], out, np.array(r["positives"]).reshape(-1, 4, 2),
                    np.array(r["negatives"]).reshape(-1, 4, 2),
                    depth=r["image"].replace("r.png", "d.tiff"), object_id=r["object_id"],
                    extra={"category": r["category"]})
        for r in records
    ]
    labels = write_table(part_path(out / "labels.parquet", shard), samples_to_table(samples, source="synthetic"))
    objects = pa.table({
        "image_id": [r["image_id"] for r in records],
        "object_id": [r["object_id"] for r in records],
        "category": [r["category"] for r in records],
        "source": [r["source"] for r in records],
        "scale": [float(r["scale"]) for r in records],
        "position": [r["position"] for r in records],
        "orientation": [r["orientation"] for r in records],
        "colour": [r["colour"] for r in records],
        "params": [json.dumps(r["params"]) for r in records],
        "face_normals": [r["face_normals"] for r in records],
        "redraws": [r["redraws"] for r in records],
    })
    objects_path = write_table(part_path(out / "objects.parquet", shard), objects, kind="objects")
    if shard[1] == 1:  # one z.txt for all shards cannot be written safely; readers take ids from objects/
        write_object_ids(out, {r["image_id"]: r["object_id"] for r in records})
    cats: dict = {}
    for r in records:
        cats[r["category"]] = cats.get(r["category"], 0) + 1
    return {
        "images": len(records),
        "categories": cats,
        "positives": int(sum(len(r["positives"]) for r in records)),
        "negatives": int(sum(len(r["negatives"]) for r in records)),
        "redraws": int(sum(r["redraws"] for r in records)),
        "labels": str(labels),
        "objects": str(objects_path),
        "camera": str(out / "camera.json"),
    }


def write_preview(out: Path, records: list[dict], path: Path) -> Path:
    """Contact sheet: images with positives (yellow/green) and negatives (red) drawn."""
    from ...datasets.drawing import RectangleStyle, contact_sheet, draw_rectangles

    neg_style = RectangleStyle((255, 0, 0), (160, 0, 0), 1)
    images, captions = [], []
    for r in records:
        img = read_rgb(out / r["image"])
        img = draw_rectangles(img, np.array(r["negatives"]).reshape(-1, 4, 2), neg_style, antialias=True)
        img = draw_rectangles(img, np.array(r["positives"]).reshape(-1, 4, 2), antialias=True)
        images.append(img)
        captions.append(f"{r['image_id']} {r['category']} {r['source'].split(':')[-1].split('/')[-1]}")
    write_rgb(path, contact_sheet(images, columns=4, captions=captions, tile=320))
    return path
