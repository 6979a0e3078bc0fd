"""The data model and its files: rectangle geometry, crops, Cornell and Jacquard
readers/writers, Parquet tables, splits and the rectangle metric.

This part imports no other part of pix2grasp.
"""

from .convert import FORMATS, convert, detect_format, evaluate, read_rectangle_table, read_samples
from .cornell import (
    CornellDataset,
    GraspSample,
    image_id_for_image,
    label_path_for_image,
    read_cornell_rectangles,
    write_cornell_rectangles,
    write_cornell_sample,
)
from .crop import SquareCrop
from .geometry import (
    affine,
    angle_difference,
    corners_to_params,
    params_to_corners,
    rectangle_iou,
    rotate,
    scale,
    translate,
    wrap_angle,
)
from .jacquard import JacquardDataset, jacquard_to_params, params_to_jacquard
from .metric import Evaluation, evaluate_rectangles, match_rectangles
from .problems import InputError, Problems
from .splits import image_wise_split, k_folds, object_wise_split
from .tables import SCHEMA_VERSION, read_table, samples_to_table, table_corners, table_to_samples, write_table

__all__ = [n for n in dir() if not n.startswith("_")]
