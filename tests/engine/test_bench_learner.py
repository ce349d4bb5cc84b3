"""``facevalue bench learner``'s dense reference is the same Sarsa(λ) as the
learner it is compared with: only the cost of a step differs."""

import numpy as np

from facevalue.engine.bench.learner import DenseSarsaReference, _noisy_faces
from facevalue.engine.learning.agents.sarsa import SarsaAgent
from facevalue.engine.learning.features import FaceFeatures


def test_the_dense_reference_learns_what_the_sparse_sarsa_learns():
    features, n_actions = FaceFeatures(), 6
    faces = _noisy_faces(np.random.default_rng(0))
    # one action allowed a step, drawn here: both take the same ones (a free
    # choice would break ties between values equal but for rounding differently)
    masks = np.eye(n_actions, dtype=np.int8)[np.random.default_rng(2).integers(n_actions, size=120)]
    sparse = SarsaAgent(features.size, n_actions, rng=np.random.default_rng(1))
    dense = DenseSarsaReference(features.size, n_actions, np.random.default_rng(1))

    def both(t):
        x = features(faces[t % len(faces)])
        vector = np.zeros(features.size)
        vector[x] = 1.0
        return x, vector

    x, vector = both(0)
    sparse.start(x, masks[0])
    dense.start(vector, masks[0])
    for t in range(1, 120):
        x, vector = both(t)
        reward = -1.0 if t % 7 == 0 else 0.0
        sparse.step(reward, x, masks[t])
        dense.step(reward, vector, masks[t])
        assert np.allclose(sparse.q_values(x), vector @ dense.w, atol=1e-9)
    assert np.allclose(sparse.w.weights, dense.w, atol=1e-9) and np.abs(dense.w).max() > 0.01
