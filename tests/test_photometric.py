import numpy as np

from pix2grasp.generators.pix2pix.photometric import draw_colour_factors, jitter_colours


def test_hue_turns_about_the_grey_axis():
    rng = np.random.default_rng(0)
    image = rng.integers(0, 256, (8, 8, 3), dtype=np.uint8)
    assert np.abs(jitter_colours(image, hue=2 * np.pi).astype(int) - image).max() <= 1  # a whole turn: unchanged
    third = jitter_colours(image, hue=2 * np.pi / 3)
    assert np.abs(third.astype(int) - image[..., [2, 0, 1]]).max() <= 1  # a third: the channels move round
    grey = np.full((3, 3, 3), 90, np.uint8)
    assert np.array_equal(jitter_colours(grey, hue=1.0, saturation=1.7), grey)  # greys stay grey


def test_saturation_contrast_and_brightness():
    image = np.zeros((2, 2, 3), np.uint8)
    image[0, 0] = (200, 40, 40)
    image[1, 1] = (40, 200, 40)
    flat = jitter_colours(image, saturation=0.0)
    assert np.all(flat.max(axis=-1) - flat.min(axis=-1) <= 1)  # grey, each pixel at its own luma
    assert flat[0, 0, 0] != flat[1, 1, 0]
    assert np.all(jitter_colours(image, contrast=0.0) == jitter_colours(image, contrast=0.0)[0, 0])  # one mean
    assert np.array_equal(jitter_colours(image, brightness=10.0).max(axis=(0, 1)), [255, 255, 255])  # clipped


def test_colour_factors_stay_in_their_ranges():
    rng = np.random.default_rng(1)
    draws = [draw_colour_factors(rng, 0.2) for _ in range(200)]
    for key in ("brightness", "contrast", "saturation"):
        values = np.array([d[key] for d in draws])
        assert values.min() >= 0.8 and values.max() <= 1.2 and values.std() > 0.05
    hues = np.array([d["hue"] for d in draws])
    assert np.abs(hues).max() <= 0.2 * np.pi and (hues < 0).any() and (hues > 0).any()

