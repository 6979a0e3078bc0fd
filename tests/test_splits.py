import numpy as np
import pytest

from pix2grasp.datasets import image_wise_split, k_folds, object_wise_split


def test_image_wise_split_is_seeded():
    a = image_wise_split(100, 0.2, 0.1, seed=5)
    assert (a == image_wise_split(100, 0.2, 0.1, seed=5)).all()
    assert not (a == image_wise_split(100, 0.2, 0.1, seed=6)).all()
    assert (a == "val").sum() == 20 and (a == "test").sum() == 10


def test_object_wise_split_keeps_objects_together():
    objects = np.repeat(np.arange(30), 4)
    s = object_wise_split(objects, 0.2, 0.2, seed=1)
    for o in range(30):
        assert len(set(s[objects == o])) == 1
    assert {"train", "val", "test"} == set(s)


def test_k_folds():
    folds = k_folds(23, 5, seed=0)
    counts = np.bincount(folds)
    assert counts.max() - counts.min() <= 1
    groups = np.repeat(np.arange(10), 3)
    gf = k_folds(30, 5, groups=groups, seed=0)
    for o in range(10):
        assert len(set(gf[groups == o])) == 1
    with pytest.raises(ValueError):
        k_folds(3, 5)
