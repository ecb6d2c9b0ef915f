"""Cable representations (OF, RF, FM, EFM), velocities from positions, missing points (Eq. 4),
feature-point configuration (Algorithm 1) and length scaling (Eq. 5).

Plain NumPy, SciPy and scikit-learn: nothing here imports MuJoCo or torch.
"""

from .feature_config import FeatureConfig, configure_feature_points, place_points, vip_scores
from .features import (
    extended_feature_map,
    feature_map,
    helix_cells,
    helix_layout,
    map_shape,
    original_features,
    relative_features,
    relative_sequence,
    sequential_feature_map,
    stacked_feature_map,
)
from .length_scaling import (
    bending_number,
    features_to_reference,
    time_scale,
    wrench_from_reference,
    wrench_to_reference,
)
from .missing import Filled, MissingPointFiller, fill_missing, interpolation_weights
from .registry import Representation, get, names
from .velocity import OnlineVelocity, finite_difference

__all__ = [
    "FeatureConfig",
    "Filled",
    "MissingPointFiller",
    "OnlineVelocity",
    "Representation",
    "bending_number",
    "configure_feature_points",
    "extended_feature_map",
    "feature_map",
    "features_to_reference",
    "fill_missing",
    "finite_difference",
    "get",
    "helix_cells",
    "helix_layout",
    "interpolation_weights",
    "map_shape",
    "names",
    "original_features",
    "place_points",
    "relative_features",
    "relative_sequence",
    "sequential_feature_map",
    "stacked_feature_map",
    "time_scale",
    "vip_scores",
    "wrench_from_reference",
    "wrench_to_reference",
]
