"""pix2grasp.robot_check."""
