"""Per-seed random streams: one generator per purpose, consumed in block-independent chunks."""
from __future__ import annotations

import numpy as np

__all__ = ["STREAMS", "NOISE_CHUNK", "seed_streams", "UniformStream"]

#: Per-seed random streams, spawned from ``np.random.SeedSequence(seed)`` in this order.
STREAMS = ("init", "replay", "mask", "explore", "env", "eval")

#: Steps of per-seed uniforms pre-drawn at once (a constant, so that the draws of
#: a seed never depend on the block it runs in).
NOISE_CHUNK = 100


def seed_streams(seed: int) -> dict[str, np.random.Generator]:
    """One generator per purpose in :data:`STREAMS`, spawned from ``SeedSequence(seed)``."""
    children = np.random.SeedSequence(int(seed)).spawn(len(STREAMS))
    return {name: np.random.Generator(np.random.PCG64(ss)) for name, ss in zip(STREAMS, children)}


class UniformStream:
    """Per-seed U[0, 1) numbers, ``width`` per step, pre-drawn ``NOISE_CHUNK`` steps at a time.

    ``next()`` returns a (P, width) float64 array; seed k's rows come from
    ``rngs[k]`` only, in a fixed order, so they do not depend on the block.
    """

    def __init__(self, rngs: list[np.random.Generator], width: int):
        self.rngs, self.width = rngs, int(width)
        self._buf = np.empty((len(rngs), NOISE_CHUNK, self.width))
        self._i = NOISE_CHUNK

    def next(self) -> np.ndarray:
        if self._i == NOISE_CHUNK:
            for k, rng in enumerate(self.rngs):
                self._buf[k] = rng.random((NOISE_CHUNK, self.width))
            self._i = 0
        out = self._buf[:, self._i]
        self._i += 1
        return out

