"""pix2grasp.generators."""
