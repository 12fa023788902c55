"""Seeded random generators derived from (seed, experiment, scenario, run index).

Every random draw of the project comes from :func:`derive_rng`, so any single point of any figure
can be recomputed alone and gives the same number (MODEL.md, "Monte Carlo and randomness").
"""

from __future__ import annotations

import zlib

import numpy as np


def _key_int(key: object) -> int:
    if isinstance(key, (int, np.integer)) and not isinstance(key, bool):
        if key < 0:
            raise ValueError(f"rng keys must be >= 0, got {key}")
        return int(key)
    return zlib.crc32(str(key).encode("utf-8"))


def derive_seed_sequence(seed: int, *keys: object) -> np.random.SeedSequence:
    """A :class:`numpy.random.SeedSequence` for ``seed`` and a path of keys (str or int)."""
    return np.random.SeedSequence(entropy=int(seed), spawn_key=tuple(_key_int(k) for k in keys))


def derive_rng(seed: int, *keys: object) -> np.random.Generator:
    """A PCG64 generator for ``seed`` and a path of keys, e.g. ``derive_rng(0, "fig1", "fov60", 3)``."""
    return np.random.Generator(np.random.PCG64(derive_seed_sequence(seed, *keys)))
