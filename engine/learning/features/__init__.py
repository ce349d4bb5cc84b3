"""State features: the task's, the face's, and the critic value's.

Calling a feature set returns its features for one state: the indices of the
active ones (``int64``), the last of which is its bias, or for a ``dense``
one the whole vector. ``size`` is the length of the vector either describes.
"""

from engine.learning.features.concat import ConcatFeatures
from engine.learning.features.face import EXPRESSIVE_POINTS, FaceFeatureConfig, FaceFeatures
from engine.learning.features.face_pca import ExpressionBasis
from engine.learning.features.normalise import level_eyes, normalise
from engine.learning.features.task import TaskFeatures
from engine.learning.features.value import ValueFeatures

__all__ = ["EXPRESSIVE_POINTS", "ConcatFeatures", "ExpressionBasis", "FaceFeatureConfig", "FaceFeatures",
           "TaskFeatures", "ValueFeatures", "level_eyes", "normalise"]
