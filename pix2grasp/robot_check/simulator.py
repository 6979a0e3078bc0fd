"""The simulated Baxter: ``example-robot-data``'s ``baxter.urdf`` in pybullet (DIRECT mode).

The URDF's left-arm joints map one to one onto the DH model's joints
(identity mapping, same zero); ``left_arm_mount -> DH frame 0`` is the
translation :data:`~.kinematics.MOUNT_TO_DH0`, and ``left_gripper`` is DH
frame 7 + :data:`~.kinematics.GRIPPER_TOOL_LENGTH` along z7.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

import numpy as np

from ..datasets.native import quiet_native_output
from .kinematics import JOINT_NAMES, MOUNT_TO_DH0

__all__ = ["baxter_urdf_path", "BaxterSim", "ReplayResult"]

_URDF_IN_PACKAGE = "share/example-robot-data/robots/baxter_description/urdf/baxter.urdf"


def baxter_urdf_path() -> Path:
    """Path of ``baxter.urdf`` installed by the ``example-robot-data`` package.

    Raises
    ------
    FileNotFoundError
        The package is not installed.
    """
    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        raise FileNotFoundError("example-robot-data is not installed: pip install example-robot-data") from None
    for f in dist.files or []:
        if str(f).endswith(_URDF_IN_PACKAGE):
            return Path(dist.locate_file(f)).resolve()
    raise FileNotFoundError("baxter.urdf not found in the example-robot-data package")


def _resolved_urdf() -> Path:
    """A copy of the URDF whose ``package://`` mesh paths are absolute, which pybullet needs."""
    import hashlib

    from ..datasets.files import write_text_atomic

    urdf = baxter_urdf_path()
    share = urdf.parents[4]  # .../share/example-robot-data/robots/baxter_description/urdf/baxter.urdf
    digest = hashlib.sha1(str(urdf).encode()).hexdigest()[:12]  # stable across processes, unlike hash()
    out = Path(tempfile.gettempdir()) / f"pix2grasp-baxter-{digest}.urdf"
    if not out.exists():
        write_text_atomic(out, urdf.read_text().replace("package://", f"{share}/"))
    return out


@dataclass
class ReplayResult:
    """What happened when a trajectory was played on the simulated Baxter.

    Attributes
    ----------
    collision_table : bool
        The arm or gripper touched the table (or another obstacle) before the last step.
    self_collision : bool
        Two non-adjacent robot links touched.
    fk_error : float
        Largest distance between pybullet's ``left_gripper`` and the DH model's, m.
    first_contact_step : int
        Step of the first contact, -1 if none.
    """

    collision_table: bool
    self_collision: bool
    fk_error: float
    first_contact_step: int


class BaxterSim:
    """A pybullet Baxter, optionally with a table (a box whose top is at ``table_height`` in DH frame 0).

    Parameters
    ----------
    table_height : float, optional
        z of the table top in DH frame 0, m; no table when None.
    table_size : tuple of float
        (x, y) extent of the table, m.
    table_centre : tuple of float
        (x, y) of the table centre in DH frame 0, m.

    Examples
    --------
    >>> sim = BaxterSim()  # doctest: +SKIP
    >>> sim.gripper_pose_dh([0, -0.55, 0, 0.75, 0, 1.26, 0])  # doctest: +SKIP
    """

    def __init__(self, table_height: float | None = None, table_size=(0.8, 1.2), table_centre=(0.8, 0.0)):
        with quiet_native_output():
            import pybullet as p

            self._p = p
            self.client = p.connect(p.DIRECT)
            flags = p.URDF_USE_SELF_COLLISION | p.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT
            self.robot = p.loadURDF(str(_resolved_urdf()), useFixedBase=True, flags=flags,
                                    physicsClientId=self.client)
        joints = {}
        links = {}
        for j in range(p.getNumJoints(self.robot, physicsClientId=self.client)):
            info = p.getJointInfo(self.robot, j, physicsClientId=self.client)
            joints[info[1].decode()] = j
            links[info[12].decode()] = j
        self.arm_joints = [joints[n] for n in JOINT_NAMES]
        self.gripper_link = links["left_gripper"]
        self.mount_link = links["left_arm_mount"]
        links[p.getBodyInfo(self.robot, physicsClientId=self.client)[0].decode()] = -1
        self.links = links
        # The moving left arm and its gripper: only their contacts with the table count.
        self.arm_links = {j for name, j in links.items() if name.startswith(("left_", "l_gripper"))
                          and name not in ("left_arm_mount",)}
        self._disable_known_contacts()
        self.table = None
        T0 = self.dh0_in_world()
        self.T_world_dh0 = T0
        if table_height is not None:
            half = [table_size[0] / 2, table_size[1] / 2, 0.02]
            centre_dh = np.array([table_centre[0], table_centre[1], table_height - 0.02])
            centre = T0[:3, :3] @ centre_dh + T0[:3, 3]
            shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=self.client)
            quat = _matrix_to_quaternion(T0[:3, :3])
            self.table = p.createMultiBody(0, shape, basePosition=centre.tolist(), baseOrientation=quat,
                                           physicsClientId=self.client)

    def _disable_known_contacts(self) -> None:
        """Ignore link pairs that may always touch: the SRDF's ``disable_collisions`` and those touching at neutral.

        The mesh model has overlapping neighbours (covers, fixed visual links);
        MoveIt's SRDF for this robot lists them, and whatever still touches at
        Baxter's neutral pose is an overlap of the model, not a collision.
        """
        import re

        from .kinematics import NEUTRAL

        p = self._p
        srdf = baxter_urdf_path().parents[1] / "srdf" / "baxter_manipulation.srdf"
        pairs = re.findall(r'<disable_collisions\s+link1="([^"]+)"\s+link2="([^"]+)"', srdf.read_text()) \
            if srdf.is_file() else []
        for a, b in pairs:
            if a in self.links and b in self.links:
                p.setCollisionFilterPair(self.robot, self.robot, self.links[a], self.links[b], 0,
                                         physicsClientId=self.client)
        self.set_joints(NEUTRAL)
        p.performCollisionDetection(physicsClientId=self.client)
        for c in p.getContactPoints(self.robot, self.robot, physicsClientId=self.client):
            p.setCollisionFilterPair(self.robot, self.robot, c[3], c[4], 0, physicsClientId=self.client)

    def close(self) -> None:
        self._p.disconnect(self.client)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def set_joints(self, q) -> None:
        """Put the left arm at ``q`` (7,), rad."""
        for j, v in zip(self.arm_joints, np.asarray(q, dtype=float)):
            self._p.resetJointState(self.robot, j, float(v), physicsClientId=self.client)

    def link_pose(self, link: int) -> np.ndarray:
        """World pose (4, 4) of a link frame (the URDF frame, not the inertial one)."""
        s = self._p.getLinkState(self.robot, link, computeForwardKinematics=True, physicsClientId=self.client)
        T = np.eye(4)
        T[:3, :3] = np.array(self._p.getMatrixFromQuaternion(s[5])).reshape(3, 3)
        T[:3, 3] = s[4]
        return T

    def dh0_in_world(self) -> np.ndarray:
        """World pose of DH frame 0: ``left_arm_mount`` shifted by :data:`MOUNT_TO_DH0`."""
        M = self.link_pose(self.mount_link)
        T = M.copy()
        T[:3, 3] = M[:3, 3] + M[:3, :3] @ MOUNT_TO_DH0
        return T

    def gripper_pose_dh(self, q) -> np.ndarray:
        """``left_gripper`` pose (4, 4) in DH frame 0 for joint angles ``q`` (7,)."""
        self.set_joints(q)
        return np.linalg.inv(self.T_world_dh0) @ self.link_pose(self.gripper_link)

    def contacts(self) -> tuple[bool, bool]:
        """(touches the table, touches itself) at the current configuration."""
        p = self._p
        p.performCollisionDetection(physicsClientId=self.client)
        table = False
        if self.table is not None:
            hits = p.getContactPoints(self.robot, self.table, physicsClientId=self.client)
            table = any(c[3] in self.arm_links for c in hits)
        own = [c for c in p.getContactPoints(self.robot, self.robot, physicsClientId=self.client) if c[8] < -1e-3]
        return table, len(own) > 0

    def replay(self, q_traj, stride: int = 5, ignore_last: int = 0) -> ReplayResult:
        """Play a joint trajectory (M, 7) and check collisions and FK agreement.

        Parameters
        ----------
        q_traj : array_like, shape (M, 7)
        stride : int
            Check every ``stride``-th step (and the last).
        ignore_last : int
            Table contact in the last ``ignore_last`` steps is the grasp
            itself, not a collision.

        Returns
        -------
        ReplayResult
        """
        from .kinematics import BAXTER_LEFT, GRIPPER_TOOL_LENGTH, forward_kinematics

        q_traj = np.asarray(q_traj, dtype=float)
        idx = np.unique(np.r_[np.arange(0, len(q_traj), max(1, stride)), len(q_traj) - 1])
        dh = forward_kinematics(q_traj[idx], BAXTER_LEFT.with_tool(GRIPPER_TOOL_LENGTH))
        table_hit = self_hit = False
        first = -1
        fk_err = 0.0
        for k, i in enumerate(idx):
            pose = self.gripper_pose_dh(q_traj[i])
            fk_err = max(fk_err, float(np.linalg.norm(pose[:3, 3] - dh[k, :3, 3])))
            t_hit, s_hit = self.contacts()
            t_hit = t_hit and i < len(q_traj) - ignore_last
            if (t_hit or s_hit) and first < 0:
                first = int(i)
            table_hit |= t_hit
            self_hit |= s_hit
        return ReplayResult(table_hit, self_hit, fk_err, first)


def _matrix_to_quaternion(R) -> list[float]:
    """(x, y, z, w) quaternion of a rotation matrix, pybullet's order."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(R).as_quat().tolist()
