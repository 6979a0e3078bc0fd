"""pix2grasp.annotator."""
