"""pix2grasp.calibration."""
