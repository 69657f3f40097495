"""Fingertip taxel readings: contact force to 8-bit values with noise and quantisation."""

import numpy as np

FULL_SCALE = 255


class TactileModel:
    """Normal force (N) on each taxel to 0 (no load) .. 255 (saturated).

    The iCub driver's raw convention is the inverse (255 = no load); this model
    publishes load-positive values, as TactileArray.msg states.
    """

    def __init__(self, full_scale_force: float, noise_std: float, rng: np.random.Generator):
        """full_scale_force: N that reads 255; noise_std: Gaussian noise in 8-bit counts."""
        if not np.isfinite(full_scale_force) or full_scale_force <= 0.0:
            raise ValueError(f'full_scale_force must be > 0 N, got {full_scale_force}')
        if not np.isfinite(noise_std) or noise_std < 0.0:
            raise ValueError(f'noise_std must be >= 0 counts, got {noise_std}')
        self.full_scale_force = float(full_scale_force)
        self.noise_std = float(noise_std)
        self.rng = rng

    def read(self, forces: np.ndarray) -> np.ndarray:
        """8-bit readings (same shape, uint8) for taxel forces (...) N >= 0."""
        counts = np.asarray(forces, dtype=float) / self.full_scale_force * FULL_SCALE
        if self.noise_std > 0.0:
            counts = counts + self.rng.normal(0.0, self.noise_std, counts.shape)
        return np.clip(np.rint(counts), 0, FULL_SCALE).astype(np.uint8)
