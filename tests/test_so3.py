"""slam.so3 against scipy's Rotation, from tiny angles (where arccos of the trace loses
half its digits) to near pi."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from slam import so3


def _rotvecs(scale: float, n: int = 200) -> np.ndarray:
    rng = np.random.default_rng(abs(round(np.log10(scale) * 10)))
    v = rng.normal(size=(n, 3))
    angle = np.minimum(scale * np.abs(rng.normal(size=n)), 3.1)  # below pi: one rotation vector
    return v / np.linalg.norm(v, axis=1, keepdims=True) * angle[:, None]


@pytest.mark.parametrize("scale", [1e-9, 1e-6, 1e-4, 2e-3, 0.3, 3.0])
def test_maps_agree_with_scipy(scale: float) -> None:
    v = _rotvecs(scale)
    ref = Rotation.from_rotvec(v)
    np.testing.assert_allclose(so3.exp(v), ref.as_matrix(), rtol=0, atol=2e-15)
    np.testing.assert_allclose(so3.quat_from_rotvec(v), ref.as_quat(), rtol=0, atol=2e-15)
    np.testing.assert_allclose(so3.matrix_from_quat(ref.as_quat()), ref.as_matrix(), rtol=0, atol=2e-15)
    # log to a relative 1e-12 of the angle at every size (arccos would give ~1e-8 rad at 1e-6)
    err = np.linalg.norm(so3.log(ref.as_matrix()) - v, axis=1)
    assert np.all(err <= 1e-12 * np.linalg.norm(v, axis=1) + 1e-15)


def test_quat_mul_is_rotation_composition() -> None:
    a, b = Rotation.from_rotvec(_rotvecs(1.0, 50)), Rotation.from_rotvec(_rotvecs(0.5, 50))
    product = so3.matrix_from_quat(so3.quat_mul(a.as_quat(), b.as_quat()))
    np.testing.assert_allclose(product, (a * b).as_matrix(), rtol=0, atol=1e-15 * 8)


def test_slerp_matches_scipy_at_and_between_keys() -> None:
    rng = np.random.default_rng(4)
    t_key = np.cumsum(rng.uniform(1e-3, 3e-3, 12))
    R_key = Rotation.from_rotvec(np.cumsum(_rotvecs(2e-3, 12), axis=0))
    t = np.concatenate([t_key, rng.uniform(t_key[0], t_key[-1], 300)])
    np.testing.assert_allclose(
        so3.slerp(t_key, R_key.as_matrix(), t), Slerp(t_key, R_key)(t).as_matrix(), atol=1e-15 * 4
    )
