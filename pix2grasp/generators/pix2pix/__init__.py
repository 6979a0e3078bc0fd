"""Pix2Pix for grasp rectangles: paired images, the networks, training and inference.

``pairs`` writes aligned A|B pairs and reads them for training;
``config`` holds the training options (torch-free, so the command line reads
its defaults without loading torch); ``networks`` the U-Net and PatchGAN;
``training`` the loop; ``inference`` a trained generator over images of any
size; ``views`` the eight symmetries of a crop that vote; ``bundle`` the
fp16 export of a generator and the model bundled with the package.
"""
