"""State features: the task's, the face's, and the critic value's.

Calling a feature set returns its features for one state: the indices of the
active ones (``int64``), the last of which is its bias, or for a ``dense``
one the whole vector. ``size`` is the length of the vector either describes.
"""

from facevalue.engine.learning.features.concat import ConcatFeatures
from facevalue.engine.learning.features.face import EXPRESSIVE_POINTS, FaceEncoder, FaceFeatureConfig, FaceFeatures
from facevalue.engine.learning.features.face_linear import DenseCoordinates
from facevalue.engine.learning.features.face_pca import ExpressionBasis, ExpressionTiles
from facevalue.engine.learning.features.face_points import CoordinateTiles, PointTiles
from facevalue.engine.learning.features.normalise import PointFilter, level_eyes, normalise
from facevalue.engine.learning.features.task import TaskFeatures
from facevalue.engine.learning.features.value import ValueFeatures

__all__ = ["EXPRESSIVE_POINTS", "ConcatFeatures", "CoordinateTiles", "DenseCoordinates", "ExpressionBasis",
           "ExpressionTiles", "FaceEncoder", "FaceFeatureConfig", "FaceFeatures", "PointFilter", "PointTiles",
           "TaskFeatures", "ValueFeatures", "level_eyes", "normalise"]
