"""Make images: synthetic scenes (``scenes``) and the Pix2Pix generator (``pix2pix``)."""
