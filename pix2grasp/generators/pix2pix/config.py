"""Named Pix2Pix training recipes: the ``TrainConfig`` fields that differ between them.

``RECIPE`` is the default of ``pix2grasp train`` and of the demo, the best of
``benchmarks/ablate_pix2pix.py`` at CPU scale: the rectangle-layer head, the
object mask as a fourth input channel, extra L1 weight on the rectangle's
pixels, the best-of-6 L1 loss and L1 x 1000. ``PAPER_RECIPE`` is the paper's
exact one (``train --paper``): the U-Net's own image output, RGB input, plain
L1 x 100 against one target. ``HEADS`` are the generator outputs to choose
from; ``region`` (the rectangle's region, drawn as its outline) scored below
``layer`` at ngf 32 on synthetic scenes but above it with small models and on
the 20 real Cornell images (README, "The Pix2Pix recipe"). Kept free of torch
so the command line can read its defaults without loading it.
"""

HEADS = ("image", "layer", "region")
RECIPE = {"head": "layer", "mask_channel": True, "edge_weight": 10.0, "best_of": 6, "lambda_l1": 1000.0}
PAPER_RECIPE = {"head": "image", "mask_channel": False, "edge_weight": 0.0, "best_of": 0, "lambda_l1": 100.0}
