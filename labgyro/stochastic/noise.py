"""Brownian increments, reproducible per path from one seed.

Path i draws from its own generator, spawned from ``numpy.random.SeedSequence(seed)``,
so a path's noise does not depend on how many other paths run with it or on how the
run is cut into chunks. ``refinement`` > 1 gives the same Brownian path seen on a
coarser grid: each coarse increment is the sum of ``refinement`` fine ones, which is
how strong convergence is measured.
"""

import math

import numpy as np

from labgyro.errors import InputError


class BrownianMotion:
    """Increments dW of ``paths`` independent standard Wiener processes, drawn in order."""

    def __init__(self, seed: int, paths: int, *, refinement: int = 1) -> None:
        if not (isinstance(paths, int) and paths >= 1):
            raise InputError(f"number of paths {paths!r} must be an integer >= 1")
        if not (isinstance(refinement, int) and refinement >= 1):
            raise InputError(f"Brownian refinement {refinement!r} must be an integer >= 1")
        if not (isinstance(seed, int) and seed >= 0):
            raise InputError(f"seed {seed!r} must be an integer >= 0")
        self.seed, self.paths, self.refinement = seed, paths, refinement
        children = np.random.SeedSequence(seed).spawn(paths)
        self._generators = [np.random.Generator(np.random.PCG64(child)) for child in children]

    def standard_normals(self, steps: int) -> np.ndarray:
        """The next ``steps`` coarse increments of every path over unit time, shape (paths, steps).

        Each is N(0, 1): the sum of ``refinement`` fine N(0, 1/refinement) increments.
        """
        fine = np.empty((self.paths, steps * self.refinement))
        for generator, row in zip(self._generators, fine, strict=True):
            generator.standard_normal(out=row)
        if self.refinement == 1:
            return fine
        return fine.reshape(self.paths, steps, self.refinement).sum(axis=2) / math.sqrt(
            self.refinement
        )

    def increments(self, steps: int, dt: float) -> np.ndarray:
        """The next ``steps`` increments dW over steps of ``dt`` (s), shape (paths, steps)."""
        return self.standard_normals(steps) * math.sqrt(dt)
