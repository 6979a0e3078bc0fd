"""pix2grasp: build robot-grasp datasets automatically.

Parts: :mod:`pix2grasp.datasets` (data model and files),
:mod:`pix2grasp.generators` (scenes, pairs, Pix2Pix), :mod:`pix2grasp.annotator`
(generated image -> label), :mod:`pix2grasp.calibration` (image -> robot) and
:mod:`pix2grasp.robot_check` (Baxter kinematics and feasibility).
"""

__version__ = "0.1.0"
