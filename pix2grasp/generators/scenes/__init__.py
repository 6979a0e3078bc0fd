"""Synthetic Cornell-style scenes: the ground truth.

``render`` draws one object on a table in pybullet and writes a Cornell tree;
``objects`` builds the regular, irregular and hollow objects; ``grasps``
derives antipodal ground-truth rectangles from the object's mask; ``checks``
measures how valid those rectangles are. The scenes import nothing of
Pix2Pix, the annotator or robot_check.
"""

from .render import CAMERAS, SceneRenderer, camera_setup, generate_scenes, image_name

__all__ = ["CAMERAS", "SceneRenderer", "camera_setup", "generate_scenes", "image_name"]
