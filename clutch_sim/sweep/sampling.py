"""Which values run `index` of a sweep has: from the seed and the index alone.

Run `index` is grid cell `index // runs` and sample `index % runs`. The grid cells are the
product of the `grid` entries in spec order, the last one changing fastest. The sampled
entries (uniform, normal, choice) are drawn in spec order from
numpy.random.Generator(PCG64(SeedSequence([seed, index]))): a run's values depend on
nothing else, so any engine may run any subset in any order."""

import math

import numpy as np

from clutch_sim.sweep.spec import Grid, SweepSpec


def grids(spec: SweepSpec) -> dict:
    return {name: dist for name, dist in spec.vary.items() if isinstance(dist, Grid)}


def run_count(spec: SweepSpec) -> int:
    return spec.runs * math.prod(len(grid.values) for grid in grids(spec).values())


def run_values(spec: SweepSpec, index: int) -> dict[str, object]:
    """The varied values of run `index` (0 <= index < run_count(spec)), in spec order."""
    if not 0 <= index < run_count(spec):
        raise IndexError(f"run {index} is not in the sweep's 0..{run_count(spec) - 1}")
    cell = _grid_cell(spec, index // spec.runs)
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([spec.seed, index])))
    return {name: cell[name] if name in cell else dist.draw(rng)
            for name, dist in spec.vary.items()}


def _grid_cell(spec: SweepSpec, cell: int) -> dict[str, object]:
    """The grid values of cell number `cell`, the last grid changing fastest."""
    values = {}
    for name, grid in reversed(grids(spec).items()):
        cell, position = divmod(cell, len(grid.values))
        values[name] = grid.values[position]
    return values
