"""Train/validation/test splits: image-wise, object-wise, and k folds.

Image-wise splits put views of one object on both sides and overstate
accuracy on new objects; object-wise splits keep every object on one side
(GG-CNN and GR-ConvNet report both).
"""

from __future__ import annotations

import numpy as np

__all__ = ["image_wise_split", "object_wise_split", "object_share", "k_folds"]


def _fractions_to_counts(n: int, val_fraction: float, test_fraction: float) -> tuple[int, int]:
    if not (0 <= val_fraction < 1 and 0 <= test_fraction < 1 and val_fraction + test_fraction < 1):
        raise ValueError(f"fractions must be in [0, 1) and sum below 1, got {val_fraction}, {test_fraction}")
    n_val = int(round(n * val_fraction))
    n_test = int(round(n * test_fraction))
    if val_fraction > 0 and n_val == 0 and n - n_test > 1:
        n_val = 1
    if test_fraction > 0 and n_test == 0 and n - n_val > 1:
        n_test = 1
    return n_val, n_test


def image_wise_split(n: int, val_fraction: float = 0.1, test_fraction: float = 0.0, seed: int = 0) -> np.ndarray:
    """Assign ``n`` images to train/val/test by a seeded shuffle.

    Parameters
    ----------
    n : int
        Number of images.
    val_fraction, test_fraction : float
        Shares of images (at least one image each when the share is non-zero).
    seed : int

    Returns
    -------
    split : ndarray of str, shape (n,)
        ``'train'``, ``'val'`` or ``'test'`` per image.

    Examples
    --------
    >>> s = image_wise_split(10, 0.2, 0.1, seed=0)
    >>> sorted((str(k), int((s == k).sum())) for k in set(s))
    [('test', 1), ('train', 7), ('val', 2)]
    """
    n_val, n_test = _fractions_to_counts(n, val_fraction, test_fraction)
    perm = np.random.default_rng(seed).permutation(n)
    split = np.full(n, "train", dtype=object)
    split[perm[:n_val]] = "val"
    split[perm[n_val : n_val + n_test]] = "test"
    return split.astype(str)


def object_wise_split(object_ids, val_fraction: float = 0.1, test_fraction: float = 0.0, seed: int = 0) -> np.ndarray:
    """Assign images to train/val/test so that no object is on two sides.

    Parameters
    ----------
    object_ids : array_like, shape (n,)
        Object identity of each image (any hashable values).
    val_fraction, test_fraction : float
        Shares of objects.
    seed : int

    Returns
    -------
    split : ndarray of str, shape (n,)

    Examples
    --------
    >>> s = object_wise_split(["a", "a", "b", "b", "c"], 0.34, seed=1)
    >>> len(set(s[:2])) == 1 and len(set(s[2:4])) == 1
    True
    """
    ids = np.asarray(object_ids, dtype=str)
    objects, inverse = np.unique(ids, return_inverse=True)
    per_object = image_wise_split(len(objects), val_fraction, test_fraction, seed)
    return per_object[inverse]


def object_share(object_ids, share: float, seed: int = 0, at_least: int = 1) -> np.ndarray:
    """Which images belong to a seeded draw of a share of the objects, whole objects.

    Bagging by object: runs given draws of their own learn from different
    objects, and together from all of them.

    Parameters
    ----------
    object_ids : array_like, shape (n,)
        Object identity of each image (strings, or values read as strings).
    share : float
        Share of the distinct objects drawn, in (0, 1]; rounded to a count.
    seed : int
        The draw: the same ids, share and seed draw the same objects.
    at_least : int
        The fewest objects drawn (all of them when there are fewer).

    Returns
    -------
    kept : ndarray of bool, shape (n,)
        True where the image's object was drawn.

    Raises
    ------
    ValueError
        ``share`` is outside (0, 1].

    References
    ----------
    Not in the paper: bagging (Breiman, "Bagging predictors", Machine
    Learning 1996), drawn over objects without replacement, as object-wise
    splits keep an object's views together.

    Examples
    --------
    >>> kept = object_share(["a", "a", "b", "c", "d"], 0.5, seed=0)
    >>> int(len({o for o, k in zip("aabcd", kept) if k})), bool(kept[0] == kept[1])
    (2, True)
    """
    if not 0.0 < share <= 1.0:
        raise ValueError(f"share must be in (0, 1], got {share}")
    ids = np.asarray(object_ids, dtype=str)
    objects = np.unique(ids)
    count = min(len(objects), max(at_least, round(share * len(objects))))
    drawn = np.random.default_rng(seed).choice(objects, size=count, replace=False)
    return np.isin(ids, drawn)


def k_folds(n: int, k: int, groups=None, seed: int = 0) -> np.ndarray:
    """Fold number per image for k-fold cross-validation.

    Parameters
    ----------
    n : int
        Number of images.
    k : int
        Number of folds, at least 2.
    groups : array_like, shape (n,), optional
        Object ids: all images of one object share a fold.
    seed : int

    Returns
    -------
    fold : ndarray of int, shape (n,)
        In ``0 .. k-1``; fold sizes differ by at most one unit (image or object).

    Examples
    --------
    >>> np.bincount(k_folds(10, 5, seed=3)).tolist()
    [2, 2, 2, 2, 2]
    """
    if k < 2:
        raise ValueError(f"k must be at least 2, got {k}")
    if groups is None:
        units, inverse = n, np.arange(n)
    else:
        _, inverse = np.unique(np.asarray(groups, dtype=str), return_inverse=True)
        units = inverse.max() + 1 if len(inverse) else 0
    if units < k:
        raise ValueError(f"cannot make {k} folds from {units} {'objects' if groups is not None else 'images'}")
    perm = np.random.default_rng(seed).permutation(units)
    fold_of_unit = np.empty(units, dtype=int)
    fold_of_unit[perm] = np.arange(units) % k
    return fold_of_unit[inverse]
