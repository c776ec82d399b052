"""Lookup tables against numpy/scipy oracles, inside and outside the breakpoint range."""

import numpy as np
import pytest
from scipy.interpolate import Akima1DInterpolator, RegularGridInterpolator

from clutch_sim.model.tables import Table1D, Table2D, TableRangeError

TOLERANCE = {"rtol": 1e-12, "atol": 1e-12}
MODES = [(i, e) for i in ("linear", "smooth") for e in ("linear", "nearest", "error")]


def random_table(rng, n):
    breakpoints = np.cumsum(rng.uniform(0.1, 2.0, n)) - 3.0
    return breakpoints, rng.normal(size=n)


def oracle_1d(xs, ys, interpolation, extrapolation, x):
    """Reference value: numpy.interp or scipy makima inside; edge value + edge slope outside."""
    if interpolation == "linear":
        inside = np.interp(x, xs, ys)
        slopes = np.diff(ys)[[0, -1]] / np.diff(xs)[[0, -1]]
    else:
        makima = Akima1DInterpolator(xs, ys, method="makima")
        inside = makima(np.clip(x, xs[0], xs[-1]))
        slopes = makima(xs[[0, -1]], nu=1)
    if extrapolation != "linear":
        slopes = (0.0, 0.0)
    below = ys[0] + slopes[0] * (x - xs[0])
    above = ys[-1] + slopes[1] * (x - xs[-1])
    return np.where(x < xs[0], below, np.where(x > xs[-1], above, inside))


def oracle_2d(row_xs, column_xs, z, interpolation, extrapolation, row_x, column_x):
    """Separable reference: along the columns for each row, then across the rows."""
    row_values = [oracle_1d(column_xs, row, interpolation, extrapolation, column_x) for row in z]
    return float(oracle_1d(row_xs, np.array(row_values), interpolation, extrapolation, row_x))


def table_values(table, xs):
    return np.array([table(float(x)) for x in xs])


# ---- 1-D inside the range ----


@pytest.mark.parametrize("n", [2, 3, 7, 20])
def test_linear_matches_numpy_interp(n):
    rng = np.random.default_rng(n)
    xs, ys = random_table(rng, n)
    table = Table1D("t", "x", xs, ys, "linear", "error")
    queries = np.concatenate([rng.uniform(xs[0], xs[-1], 500), xs])
    np.testing.assert_allclose(
        table_values(table, queries), np.interp(queries, xs, ys), **TOLERANCE
    )


@pytest.mark.parametrize("n", [3, 4, 5, 9, 25])
def test_smooth_matches_scipy_makima(n):
    rng = np.random.default_rng(100 + n)
    xs, ys = random_table(rng, n)
    table = Table1D("t", "x", xs, ys, "smooth", "error")
    queries = np.concatenate([rng.uniform(xs[0], xs[-1], 500), xs])
    expected = Akima1DInterpolator(xs, ys, method="makima")(queries)
    np.testing.assert_allclose(table_values(table, queries), expected, **TOLERANCE)


def test_smooth_flat_segments_do_not_overshoot():
    xs = np.array([0.0, 1.0, 2.0, 3.0, 4.5, 5.0, 6.0, 8.0, 9.0])
    ys = np.array([0.3, 0.3, 0.3, 0.5, 0.5, 0.5, 0.2, 0.2, 0.2])
    table = Table1D("t", "x", xs, ys, "smooth", "nearest")
    queries = np.linspace(xs[0], xs[-1], 2001)
    values = table_values(table, queries)
    expected = Akima1DInterpolator(xs, ys, method="makima")(queries)
    np.testing.assert_allclose(values, expected, **TOLERANCE)
    assert values.min() >= 0.2 and values.max() <= 0.5
    for low, high in [(0.0, 2.0), (3.0, 5.0), (6.0, 9.0)]:
        flat = values[(queries >= low) & (queries <= high)]
        np.testing.assert_allclose(flat, flat[0], rtol=0, atol=1e-15)


@pytest.mark.parametrize(("interpolation", "extrapolation"), MODES)
def test_1d_values_at_breakpoints_are_exact(interpolation, extrapolation):
    xs, ys = random_table(np.random.default_rng(7), 6)
    table = Table1D("t", "x", xs, ys, interpolation, extrapolation)
    assert [table(x) for x in xs] == list(ys)
    assert type(table(float(xs[2]))) is float


# ---- 1-D outside the range ----


@pytest.mark.parametrize(
    ("interpolation", "n"), [("linear", 2), ("linear", 5), ("smooth", 3), ("smooth", 6)]
)
def test_1d_linear_extrapolation_continues_the_edge_slope(interpolation, n):
    xs, ys = random_table(np.random.default_rng(n), n)
    table = Table1D("t", "x", xs, ys, interpolation, "linear")
    if interpolation == "linear":
        slope_low = (ys[1] - ys[0]) / (xs[1] - xs[0])
        slope_high = (ys[-1] - ys[-2]) / (xs[-1] - xs[-2])
    else:
        slope_low, slope_high = Akima1DInterpolator(xs, ys, method="makima")(xs[[0, -1]], nu=1)
    for distance in (1e-9, 0.5, 3.0, 100.0):
        assert table(xs[0] - distance) == pytest.approx(ys[0] - slope_low * distance, rel=1e-12)
        assert table(xs[-1] + distance) == pytest.approx(ys[-1] + slope_high * distance, rel=1e-12)


@pytest.mark.parametrize("interpolation", ["linear", "smooth"])
def test_1d_nearest_extrapolation_holds_the_edge_value(interpolation):
    xs, ys = random_table(np.random.default_rng(3), 5)
    table = Table1D("t", "x", xs, ys, interpolation, "nearest")
    for distance in (1e-9, 0.5, 1e6):
        assert table(xs[0] - distance) == ys[0]
        assert table(xs[-1] + distance) == ys[-1]


@pytest.mark.parametrize("interpolation", ["linear", "smooth"])
def test_1d_error_extrapolation_raises_outside_only(interpolation):
    table = Table1D(
        "friction.kinetic_coefficient_vector",
        "relative velocity",
        [0.0, 100.0, 300.0],
        [0.4, 0.35, 0.3],
        interpolation,
        "error",
    )
    with pytest.raises(TableRangeError) as raised:
        table(350.0)
    assert str(raised.value) == (
        "friction.kinetic_coefficient_vector: relative velocity 350.0 is outside the table"
        " range [0.0, 300.0] (extrapolation: error)"
    )
    with pytest.raises(TableRangeError, match=r"friction\.kinetic_coefficient_vector: .* -0\.25 "):
        table(-0.25)
    with pytest.raises(TableRangeError, match="nan"):
        table(float("nan"))
    assert issubclass(TableRangeError, ValueError)
    assert table(0.0) == 0.4 and table(300.0) == 0.3


@pytest.mark.parametrize(("interpolation", "extrapolation"), MODES)
def test_1d_everywhere_matches_the_oracle(interpolation, extrapolation):
    rng = np.random.default_rng(11)
    xs, ys = random_table(rng, 8)
    table = Table1D("t", "x", tuple(xs), list(ys), interpolation, extrapolation)
    low, high = (xs[0], xs[-1]) if extrapolation == "error" else (xs[0] - 5, xs[-1] + 5)
    queries = rng.uniform(low, high, 300)
    np.testing.assert_allclose(
        table_values(table, queries),
        oracle_1d(xs, ys, interpolation, extrapolation, queries),
        rtol=1e-12,
        atol=1e-11,
    )


# ---- 2-D ----


def random_grid(rng, rows, columns):
    row_xs, _ = random_table(rng, rows)
    column_xs, _ = random_table(rng, columns)
    return 10.0 * row_xs, column_xs, rng.uniform(0.1, 0.5, (rows, columns))


@pytest.mark.parametrize(("rows", "columns"), [(2, 2), (2, 5), (4, 3), (9, 6)])
def test_2d_linear_matches_regular_grid_interpolator(rows, columns):
    rng = np.random.default_rng(rows * 10 + columns)
    row_xs, column_xs, z = random_grid(rng, rows, columns)
    table = Table2D("t", "r", "c", row_xs, column_xs, z, "linear", "error")
    reference = RegularGridInterpolator((row_xs, column_xs), z, method="linear")
    points = np.column_stack(
        [rng.uniform(row_xs[0], row_xs[-1], 400), rng.uniform(column_xs[0], column_xs[-1], 400)]
    )
    points[:40, 0] = rng.choice(row_xs, 40)  # on grid lines
    points[40:80, 1] = rng.choice(column_xs, 40)
    values = np.array([table(r, c) for r, c in points])
    np.testing.assert_allclose(values, reference(points), **TOLERANCE)


def test_2d_linear_extrapolation_matches_regular_grid_interpolator():
    rng = np.random.default_rng(5)
    row_xs, column_xs, z = random_grid(rng, 4, 5)
    table = Table2D("t", "r", "c", row_xs, column_xs, z, "linear", "linear")
    reference = RegularGridInterpolator(
        (row_xs, column_xs), z, method="linear", bounds_error=False, fill_value=None
    )
    points = np.column_stack(
        [
            rng.uniform(row_xs[0] - 30, row_xs[-1] + 30, 400),
            rng.uniform(column_xs[0] - 3, column_xs[-1] + 3, 400),
        ]
    )
    values = np.array([table(r, c) for r, c in points])
    np.testing.assert_allclose(values, reference(points), rtol=1e-12, atol=1e-11)


@pytest.mark.parametrize(("rows", "columns"), [(3, 3), (3, 8), (5, 4), (10, 9)])
def test_2d_smooth_matches_separable_makima(rows, columns):
    rng = np.random.default_rng(rows * 100 + columns)
    row_xs, column_xs, z = random_grid(rng, rows, columns)
    table = Table2D("t", "r", "c", row_xs, column_xs, z, "smooth", "error")
    row_queries = rng.uniform(row_xs[0], row_xs[-1], 150)
    column_queries = rng.uniform(column_xs[0], column_xs[-1], 150)
    for r, c in zip(row_queries, column_queries, strict=True):
        expected = oracle_2d(row_xs, column_xs, z, "smooth", "error", r, c)
        assert table(r, c) == pytest.approx(expected, rel=1e-12, abs=1e-12)


@pytest.mark.parametrize(("interpolation", "extrapolation"), MODES)
def test_2d_values_at_grid_points_are_exact(interpolation, extrapolation):
    row_xs, column_xs, z = random_grid(np.random.default_rng(2), 4, 5)
    table = Table2D("t", "r", "c", row_xs, column_xs, z.tolist(), interpolation, extrapolation)
    for i, r in enumerate(row_xs):
        for j, c in enumerate(column_xs):
            assert table(r, c) == z[i][j]


@pytest.mark.parametrize("interpolation", ["linear", "smooth"])
@pytest.mark.parametrize("extrapolation", ["linear", "nearest"])
def test_2d_extrapolation_per_dimension_matches_the_oracle(interpolation, extrapolation):
    rng = np.random.default_rng(9)
    row_xs, column_xs, z = random_grid(rng, 5, 6)
    table = Table2D("t", "r", "c", row_xs, column_xs, z, interpolation, extrapolation)
    row_inside = rng.uniform(row_xs[0], row_xs[-1], 8)
    column_inside = rng.uniform(column_xs[0], column_xs[-1], 8)
    row_outside = np.concatenate(
        [row_xs[0] - rng.uniform(0, 50, 4), row_xs[-1] + rng.uniform(0, 50, 4)]
    )
    column_outside = np.concatenate(
        [column_xs[0] - rng.uniform(0, 5, 4), column_xs[-1] + rng.uniform(0, 5, 4)]
    )
    cases = [
        (row_outside, column_inside),
        (row_inside, column_outside),
        (row_outside, column_outside),
    ]
    for rows, columns in cases:
        for r, c in zip(rows, columns, strict=True):
            expected = oracle_2d(row_xs, column_xs, z, interpolation, extrapolation, r, c)
            assert table(r, c) == pytest.approx(expected, rel=1e-12, abs=1e-11)


@pytest.mark.parametrize("interpolation", ["linear", "smooth"])
def test_2d_nearest_extrapolation_holds_the_edge(interpolation):
    row_xs, column_xs, z = random_grid(np.random.default_rng(4), 4, 4)
    table = Table2D("t", "r", "c", row_xs, column_xs, z, interpolation, "nearest")
    assert table(row_xs[0] - 1e3, column_xs[0] - 1e3) == z[0][0]
    assert table(row_xs[-1] + 1e3, column_xs[-1] + 1e3) == z[-1][-1]
    assert table(row_xs[0] - 1e3, column_xs[-1] + 1e3) == z[0][-1]
    column_x = 0.5 * (column_xs[1] + column_xs[2])
    assert table(row_xs[-1] + 7.0, column_x) == table(row_xs[-1], column_x)
    row_x = 0.3 * row_xs[1] + 0.7 * row_xs[2]
    assert table(row_x, column_xs[0] - 7.0) == table(row_x, column_xs[0])


@pytest.mark.parametrize("interpolation", ["linear", "smooth"])
def test_2d_error_extrapolation_names_the_table_input_and_value(interpolation):
    table = Table2D(
        "friction.kinetic_coefficient_matrix",
        "temperature",
        "relative velocity",
        [250.0, 300.0, 400.0],
        [0.0, 100.0, 300.0],
        [[0.4, 0.35, 0.3], [0.38, 0.33, 0.29], [0.3, 0.28, 0.25]],
        interpolation,
        "error",
    )
    with pytest.raises(TableRangeError) as raised:
        table(300.0, 350.0)
    assert str(raised.value) == (
        "friction.kinetic_coefficient_matrix: relative velocity 350.0 is outside the table"
        " range [0.0, 300.0] (extrapolation: error)"
    )
    with pytest.raises(TableRangeError, match=r"kinetic_coefficient_matrix: temperature 200\.0 "):
        table(200.0, 50.0)
    with pytest.raises(TableRangeError, match=r"temperature 401\.5 .*\[250\.0, 400\.0\]"):
        table(401.5, -1.0)
    assert table(250.0, 0.0) == 0.4 and table(400.0, 300.0) == 0.25
