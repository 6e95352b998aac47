"""The load cell: additive Gaussian noise and the resolution of its read-out (quantisation).

Noise is drawn for the whole campaign up front from the seed, indexed by sample, so a run is
deterministic and gives the same measured forces whichever runner (offline or DDS) asks.
"""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LoadCell:
    """A load cell: white noise of std noise_sigma_N and a read-out resolution (N; 0: none);
    `measure` gives what it shows for a true force."""
    noise_sigma_N: float = 0.0
    resolution_N: float = 0.0

    @property
    def ideal(self) -> bool:
        return self.noise_sigma_N == 0.0 and self.resolution_N == 0.0

    def noise(self, n: int, seed: int) -> np.ndarray:
        if self.noise_sigma_N == 0.0:
            return np.zeros(n)
        rng = np.random.default_rng(seed)
        return self.noise_sigma_N * rng.standard_normal(n)

    def measure(self, force_N, noise_N):
        """What the read-out shows for a true force; one expression for floats and arrays."""
        f = force_N + noise_N
        if self.resolution_N > 0.0:
            f = self.resolution_N * np.round(f / self.resolution_N)
        return f
