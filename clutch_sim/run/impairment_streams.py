"""Each impairment's random stream: seeded, one draw per publish period, bit for bit the
same on every numpy version (issue 25).

The recipe is a reproducibility contract; changing any step changes every impaired run:

1. Seeding: `numpy.random.SeedSequence(entropy=seed, spawn_key=tuple(name.encode("utf-8")))`,
   `seed` an integer in [0, 2**64), the name's UTF-8 bytes as the spawn key (so equal seeds on
   two impairments give different streams), and a `numpy.random.PCG64` bit generator on it.
   Both algorithms are fixed by numpy's stability policy for bit generators and seeding.
2. Each publish period of simulated time, t = 0 included, `draw()` takes exactly three raw
   64-bit outputs r0, r1, r2 of `PCG64.random_raw`, whatever is used of them (fetched in
   blocks of 256 periods: the same sequence).
3. Uniforms in [0, 1): u_i = (r_i >> 11) * 2**-53, exact in binary64.
4. normal = sqrt(-2 ln(1 - u0)) * cos(2 pi u1) (Box-Muller, cosine branch only; 1 - u0 in
   (0, 1] so the logarithm is finite), computed with Python's `math` in binary64;
   uniform = u2.

numpy's Generator transforms (`standard_normal`, `random`) are not used: their algorithms
may change between numpy versions. ~/reset does not restart a stream: simulated time runs
on, and so do the draws.
"""

import math

import numpy as np

DRAWS_PER_PERIOD = 3  # two for the normal, one for the uniform
SEED_LIMIT = 2**64
BUFFERED_PERIODS = 256  # raw outputs taken in blocks: the same sequence, one numpy call


def uniform_from_raw(raw: int) -> float:
    """The top 53 bits of a raw 64-bit output as a uniform in [0, 1)."""
    return (raw >> 11) * 2.0**-53


class ImpairmentStream:
    """The random stream of the impairment `name`, seeded with `seed`."""

    def __init__(self, seed: int, name: str):
        if not 0 <= seed < SEED_LIMIT:
            raise ValueError(f"impairment {name!r}: seed {seed} is not in [0, 2**64)")
        sequence = np.random.SeedSequence(entropy=seed, spawn_key=tuple(name.encode("utf-8")))
        self._bit_generator = np.random.PCG64(sequence)
        self._raws: list[int] = []
        self._next = 0  # index in _raws of the next period's first raw output

    def draw(self) -> tuple[float, float]:
        """One publish period's (normal, uniform): a standard normal and a uniform in [0, 1).
        Call it once every period, used or not."""
        if self._next == len(self._raws):
            block = self._bit_generator.random_raw(DRAWS_PER_PERIOD * BUFFERED_PERIODS)
            self._raws = block.tolist()
            self._next = 0
        raw_radius, raw_angle, raw_uniform = self._raws[self._next:self._next + DRAWS_PER_PERIOD]
        self._next += DRAWS_PER_PERIOD
        radius = math.sqrt(-2.0 * math.log(1.0 - uniform_from_raw(raw_radius)))
        normal = radius * math.cos(2.0 * math.pi * uniform_from_raw(raw_angle))
        return normal, uniform_from_raw(raw_uniform)
