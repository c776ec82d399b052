"""Each impairment's random stream: seeded, one draw per publish period, bit for bit the
same on every numpy version (issue 25).

The recipe is a reproducibility contract; changing any step changes every impaired run:

1. Seeding: `numpy.random.SeedSequence(entropy=seed, spawn_key=tuple(name.encode("utf-8")))`,
   `seed` an integer in [0, 2**64), the name's UTF-8 bytes as the spawn key (so equal seeds on
   two impairments give different streams), and a `numpy.random.PCG64` bit generator on it.
   Both algorithms are fixed by numpy's stability policy for bit generators and seeding.
2. Each publish period of simulated time, t = 0 included, takes exactly three raw 64-bit
   outputs r0, r1, r2 of `PCG64.random_raw`, whatever is used of them: period k's are
   outputs 3k, 3k + 1 and 3k + 2 (fetched in blocks of up to 256 periods, periods no one
   looks up skipped with `PCG64.advance`: the same sequence; a transform no one uses is not
   computed).
3. Uniforms in [0, 1): u_i = (r_i >> 11) * 2**-53, exact in binary64 (so numpy, which
   computes a block's at once, gives the same bits as Python would).
4. normal = sqrt(-2 ln(1 - u0)) * cos(2 pi u1) (Box-Muller, cosine branch only; 1 - u0 in
   (0, 1] so the logarithm is finite), computed with Python's `math` in binary64, 2 pi as
   the double 2.0 * math.pi; uniform = u2.

numpy's Generator transforms (`standard_normal`, `random`) are not used: their algorithms
may change between numpy versions. ~/reset does not restart a stream: simulated time runs
on, and so do the draws.
"""

import math
import zlib

import numpy as np

DRAWS_PER_PERIOD = 3  # two for the normal, one for the uniform
SEED_LIMIT = 2**64
BUFFERED_PERIODS = 256  # raw outputs taken in blocks: the same sequence, one numpy call
_TWO_PI = 2.0 * math.pi


class ImpairmentStream:
    """The random stream of the impairment `name`, seeded with `seed`: `normal(period)` and
    `uniform(period)` of publish period `period` (0 at t = 0), looked up as needed, periods
    never going back."""

    __slots__ = ("_bit_generator", "_end", "_first", "_name", "_uniforms")

    def __init__(self, seed: int, name: str):
        if not 0 <= seed < SEED_LIMIT:
            raise ValueError(f"impairment {name!r}: seed {seed} is not in [0, 2**64)")
        sequence = np.random.SeedSequence(entropy=seed, spawn_key=tuple(name.encode("utf-8")))
        self._bit_generator = np.random.PCG64(sequence)
        self._name = name
        # The first block is shorter by a share fixed by the name, so that the streams of a
        # run fetch their blocks in different periods (the same sequence either way).
        first_periods = BUFFERED_PERIODS - zlib.crc32(name.encode("utf-8")) % (
            BUFFERED_PERIODS // 2)
        self._fetch(0, first_periods)

    def _fetch(self, period: int, periods: int = BUFFERED_PERIODS) -> None:
        """The block of `periods` periods from `period` on; the periods between the last
        block and it are skipped (their raw outputs, three a period, stay in the
        sequence)."""
        if period:
            if period < self._first:
                raise ValueError(f"impairment {self._name!r}: period {period} is before "
                                 f"period {self._first}, whose draws were taken")
            self._bit_generator.advance(DRAWS_PER_PERIOD * (period - self._end))
        raws = self._bit_generator.random_raw(DRAWS_PER_PERIOD * periods)
        self._uniforms = ((raws >> np.uint64(11)).astype(np.float64) * 2.0**-53).tolist()  # u_i
        self._first, self._end = period, period + periods

    def normal(self, period: int) -> float:
        """The standard normal of publish period `period`."""
        if not self._first <= period < self._end:
            self._fetch(period)
        k = DRAWS_PER_PERIOD * (period - self._first)
        uniforms = self._uniforms
        return math.sqrt(-2.0 * math.log(1.0 - uniforms[k])) * math.cos(
            _TWO_PI * uniforms[k + 1])

    def uniform(self, period: int) -> float:
        """The uniform in [0, 1) of publish period `period`."""
        if not self._first <= period < self._end:
            self._fetch(period)
        return self._uniforms[DRAWS_PER_PERIOD * (period - self._first) + 2]
