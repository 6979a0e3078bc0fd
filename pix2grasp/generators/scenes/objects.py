"""Objects for synthetic scenes, built in a pybullet world: solid primitives, hollow shapes, meshes.

Categories:

* ``regular`` - solid primitives (box, cylinder, sphere, capsule) of random size;
* ``irregular`` - meshes shipped in ``pybullet_data`` (its ``random_urdfs``
  set, the duck and the teddy), scaled to a graspable size;
* ``hollow`` - objects with an opening seen from above, built from
  primitive pieces: rings, square frames, U-shapes and open cups.

Colours are drawn away from the rectangle colours (green and yellow hues).
"""

from __future__ import annotations

import colorsys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["CATEGORIES", "ObjectSpec", "draw_object", "build_object", "object_colour", "mesh_sources"]

CATEGORIES = ("regular", "irregular", "hollow")
REGULAR_SHAPES = ("box", "cylinder", "sphere", "capsule")
HOLLOW_SHAPES = ("ring", "frame", "u_shape", "open_cup")


@dataclass
class ObjectSpec:
    """What to build: category, shape or mesh, sizes (m) and colour (RGB in [0, 1])."""

    category: str
    source: str
    colour: tuple
    params: dict = field(default_factory=dict)
    yaw: float = 0.0
    tumble: bool = False  # start at a random orientation (meshes) rather than upright


def object_colour(rng: np.random.Generator) -> tuple:
    """A saturated colour whose hue avoids yellow and green (roughly 40-170 deg)."""
    hue = (rng.uniform(170, 400) % 360) / 360.0
    sat = rng.uniform(0.45, 0.95)
    val = rng.uniform(0.25, 0.8)
    return tuple(float(c) for c in colorsys.hsv_to_rgb(hue, sat, val))


def mesh_sources() -> list[str]:
    """Mesh URDFs of ``pybullet_data`` used for irregular objects, relative to its folder."""
    import pybullet_data

    root = Path(pybullet_data.getDataPath())
    found = sorted(p.relative_to(root).as_posix() for p in (root / "random_urdfs").glob("*/*.urdf"))
    found += [f for f in ("duck_vhacd.urdf", "teddy_vhacd.urdf") if (root / f).is_file()]
    return found


def draw_object(category: str, rng: np.random.Generator, meshes: list[str]) -> ObjectSpec:
    """Draw a random object of a category."""
    colour = object_colour(rng)
    yaw = float(rng.uniform(-np.pi, np.pi))
    if category == "regular":
        shape = str(rng.choice(REGULAR_SHAPES))
        if shape == "box":
            # One side fits the default 10 cm opening; the other may not.
            params = {"size": [float(rng.uniform(0.06, 0.17)), float(rng.uniform(0.03, 0.08)),
                               float(rng.uniform(0.02, 0.07))]}
        elif shape == "cylinder":
            params = {"radius": float(rng.uniform(0.02, 0.04)), "length": float(rng.uniform(0.05, 0.15)),
                      "lying": bool(rng.random() < 0.5)}
        elif shape == "sphere":
            params = {"radius": float(rng.uniform(0.025, 0.04))}
        else:
            params = {"radius": float(rng.uniform(0.015, 0.035)), "length": float(rng.uniform(0.04, 0.11))}
        return ObjectSpec("regular", f"primitive:{shape}", colour, params, yaw)
    if category == "hollow":
        shape = str(rng.choice(HOLLOW_SHAPES))
        outer = float(rng.uniform(0.035, 0.06))
        wall = float(rng.uniform(0.008, 0.014))
        params = {"outer": outer, "wall": wall, "height": float(rng.uniform(0.015, 0.05))}
        return ObjectSpec("hollow", f"hollow:{shape}", colour, params, yaw)
    if category == "irregular":
        mesh = meshes[int(rng.integers(len(meshes)))]
        params = {"size": float(rng.uniform(0.07, 0.16))}
        return ObjectSpec("irregular", f"mesh:{mesh}", colour, params, yaw, tumble=True)
    raise ValueError(f"unknown category {category!r}; choose from {', '.join(CATEGORIES)}")


def _quat(p, roll=0.0, pitch=0.0, yaw=0.0):
    return p.getQuaternionFromEuler([roll, pitch, yaw])


def _compound_body(p, pieces, colour, base_position, orientation, client):
    """One rigid body from box/cylinder pieces ``(kind, dims, position, yaw)``, joined by fixed links.

    (pybullet's ``createVisualShapeArray`` crashes on some builds; fixed links do the same job.)
    """
    rgba = list(colour) + [1.0]
    cols, vis = [], []
    for kind, dims, _, _ in pieces:
        if kind == "box":
            cols.append(p.createCollisionShape(p.GEOM_BOX, halfExtents=dims, physicsClientId=client))
            vis.append(p.createVisualShape(p.GEOM_BOX, halfExtents=dims, rgbaColor=rgba, physicsClientId=client))
        else:
            cols.append(p.createCollisionShape(p.GEOM_CYLINDER, radius=dims[0], height=dims[1],
                                               physicsClientId=client))
            vis.append(p.createVisualShape(p.GEOM_CYLINDER, radius=dims[0], length=dims[1], rgbaColor=rgba,
                                           physicsClientId=client))
    n = len(pieces) - 1
    first = pieces[0]
    return p.createMultiBody(
        baseMass=0.02, baseCollisionShapeIndex=cols[0], baseVisualShapeIndex=vis[0],
        basePosition=base_position, baseOrientation=orientation,
        baseInertialFramePosition=[0, 0, 0],
        linkMasses=[0.02] * n, linkCollisionShapeIndices=cols[1:], linkVisualShapeIndices=vis[1:],
        linkPositions=[list(np.subtract(pc[2], first[2])) for pc in pieces[1:]],
        linkOrientations=[_quat(p, yaw=pc[3] - first[3]) for pc in pieces[1:]],
        linkInertialFramePositions=[[0, 0, 0]] * n, linkInertialFrameOrientations=[[0, 0, 0, 1]] * n,
        linkParentIndices=[0] * n, linkJointTypes=[p.JOINT_FIXED] * n, linkJointAxis=[[0, 0, 1]] * n,
        physicsClientId=client,
    )


def _hollow_pieces(shape: str, outer: float, wall: float, height: float):
    hz = height / 2
    if shape in ("ring", "open_cup"):
        n = 16
        r = outer - wall / 2
        seg = 2 * np.pi * r / n * 0.62  # half length of each wall piece, overlapping its neighbours
        pieces = [("box", [wall / 2, seg, hz], [r * np.cos(a), r * np.sin(a), 0.0], float(a))
                  for a in np.linspace(0, 2 * np.pi, n, endpoint=False)]
        if shape == "open_cup":
            pieces.append(("cylinder", [outer * 0.98, 0.004], [0.0, 0.0, -hz + 0.002], 0.0))
        return pieces
    if shape == "frame":
        c = outer - wall / 2
        return [("box", [outer, wall / 2, hz], [0, c, 0], 0.0), ("box", [outer, wall / 2, hz], [0, -c, 0], 0.0),
                ("box", [wall / 2, outer - wall, hz], [c, 0, 0], 0.0),
                ("box", [wall / 2, outer - wall, hz], [-c, 0, 0], 0.0)]
    if shape == "u_shape":
        c = outer - wall / 2
        return [("box", [outer, wall / 2, hz], [0, -c, 0], 0.0),
                ("box", [wall / 2, outer - wall / 2, hz], [c, wall / 2, 0], 0.0),
                ("box", [wall / 2, outer - wall / 2, hz], [-c, wall / 2, 0], 0.0)]
    raise ValueError(f"unknown hollow shape {shape!r}")


def build_object(p, spec: ObjectSpec, position, client: int, rng: np.random.Generator) -> tuple[int, dict]:
    """Create the object in the world at ``position`` (x, y, z of its base); returns (body id, metadata)."""
    kind, _, name = spec.source.partition(":")
    colour = list(spec.colour) + [1.0]
    orientation = _quat(p, yaw=spec.yaw)
    meta: dict = {"scale": 1.0}
    if kind == "primitive":
        if name == "box":
            half = [s / 2 for s in spec.params["size"]]
            col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=client)
            vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=colour, physicsClientId=client)
            lift = half[2]
        elif name in ("cylinder", "capsule"):
            geom = p.GEOM_CYLINDER if name == "cylinder" else p.GEOM_CAPSULE
            r, L = spec.params["radius"], spec.params["length"]
            col = p.createCollisionShape(geom, radius=r, height=L, physicsClientId=client)
            vis = p.createVisualShape(geom, radius=r, length=L, rgbaColor=colour, physicsClientId=client)
            lying = name == "capsule" or spec.params.get("lying", False)
            orientation = _quat(p, roll=np.pi / 2 if lying else 0.0, yaw=spec.yaw)
            lift = r if lying else L / 2
        else:
            r = spec.params["radius"]
            col = p.createCollisionShape(p.GEOM_SPHERE, radius=r, physicsClientId=client)
            vis = p.createVisualShape(p.GEOM_SPHERE, radius=r, rgbaColor=colour, physicsClientId=client)
            lift = r
        body = p.createMultiBody(0.1, col, vis, [position[0], position[1], position[2] + lift + 0.002], orientation,
                                 physicsClientId=client)
    elif kind == "hollow":
        pieces = _hollow_pieces(name, spec.params["outer"], spec.params["wall"], spec.params["height"])
        # The base is the first piece: place the body so the pieces keep their layout around (x, y).
        R = np.array(p.getMatrixFromQuaternion(orientation)).reshape(3, 3)
        offset = R @ np.asarray(pieces[0][2], dtype=float)
        base = [position[0] + offset[0], position[1] + offset[1], position[2] + spec.params["height"] / 2 + 0.002
                + offset[2]]
        body = _compound_body(p, pieces, spec.colour, base, _quat(p, yaw=spec.yaw + pieces[0][3]), client)
    elif kind == "mesh":
        import pybullet_data

        path = str(Path(pybullet_data.getDataPath()) / name)
        tumble = _quat(p, *rng.uniform(-np.pi, np.pi, 3)) if spec.tumble else orientation
        body = p.loadURDF(path, [0, 0, 1], tumble, physicsClientId=client)
        lo, hi = p.getAABB(body, physicsClientId=client)
        extent = max(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2], 1e-4)
        p.removeBody(body, physicsClientId=client)
        scale = spec.params["size"] / extent
        body = p.loadURDF(path, [0, 0, 1], tumble, globalScaling=scale, physicsClientId=client)
        lo, hi = p.getAABB(body, physicsClientId=client)
        pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=client)
        # Put the mesh's lowest point just above the table under the requested position.
        shift = [position[0] - (lo[0] + hi[0]) / 2, position[1] - (lo[1] + hi[1]) / 2, position[2] - lo[2] + 0.003]
        p.resetBasePositionAndOrientation(body, [pos[i] + shift[i] for i in range(3)], orn, physicsClientId=client)
        meta["scale"] = float(scale)
    else:
        raise ValueError(f"unknown object source {spec.source!r}")
    for link in range(-1, p.getNumJoints(body, physicsClientId=client)):
        p.changeVisualShape(body, link, rgbaColor=colour, textureUniqueId=-1, physicsClientId=client)
    p.changeDynamics(body, -1, lateralFriction=0.8, rollingFriction=0.001, spinningFriction=0.001,
                     physicsClientId=client)
    return body, meta
