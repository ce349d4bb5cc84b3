"""State features: the task's, the face's, and the critic value's.

Calling a feature set returns its features for one state: the indices of the
active ones (``int64``), the last of which is its bias. ``size`` is the
length of the binary vector they describe.
"""

from .concat import ConcatFeatures
from .face import FaceEncoder, FaceFeatures
from .face_config import EXPRESSIVE_POINTS, FaceFeatureConfig
from .face_pca import ExpressionBasis, ExpressionTiles
from .face_points import PointTiles
from .normalise import PointFilter, level_eyes, normalise
from .task import TaskFeatures
from .value import ValueFeatures

__all__ = ["EXPRESSIVE_POINTS", "ConcatFeatures", "ExpressionBasis", "ExpressionTiles", "FaceEncoder",
           "FaceFeatureConfig", "FaceFeatures", "PointFilter", "PointTiles", "TaskFeatures", "ValueFeatures",
           "level_eyes", "normalise"]
