"""``uamctl.control.rotation.norm`` is ``np.linalg.norm`` bit for bit on the loop's vectors."""

from __future__ import annotations

import math

import numpy as np

from uamctl.control.rotation import norm


def test_norm_is_numpy_norm_bit_for_bit() -> None:
    """Seeded random 3- and 4-vectors over twelve decades, signed zeros, inf and NaN: the fusion
    and the plausibility gates replaced ``np.linalg.norm`` with it and their outputs must not move."""
    rng = np.random.default_rng(13)
    for n in (3, 4):
        x = rng.normal(size=(20000, n)) * 10.0 ** rng.uniform(-6, 6, size=(20000, 1))
        for v in x:
            assert norm(v.tolist()) == float(np.linalg.norm(v))
    assert norm([0.0, -0.0, 0.0]) == 0.0
    assert norm([math.inf, 1.0, 0.0]) == math.inf
    assert math.isnan(norm([math.nan, 1.0, 0.0]))
