"""Lookup tables like Simscape's PS Lookup Table (1D) and (2D).

Interpolation is "linear" (piecewise linear, bilinear in 2-D) or "smooth" (modified Akima,
MATLAB's makima; tensor-product in 2-D). Extrapolation is "linear" (continue with the
interpolant's slope at the edge), "nearest" (hold the edge value) or "error" (raise
TableRangeError). Breakpoints, values and queries are in whatever units the caller uses.

Each table is stored as polynomial pieces (start, c0, c1, c2, c3), evaluated as
c0 + c1*u + c2*u**2 + c3*u**3 with u = x - start. For n breakpoints there are n + 1 pieces:
piece 0 for x < breakpoints[0], piece k for breakpoints[k-1] <= x < breakpoints[k], and
piece n for x >= breakpoints[-1], so `bisect_right(breakpoints, x)` is the piece index.
Outside the range a piece is a straight line (slope 0 for "nearest" and "error").
Calls use plain float arithmetic only: they run once per simulation step.
"""

from bisect import bisect_right

from clutch_sim.model.stop import PlantStop

INTERPOLATIONS = ("linear", "smooth")
EXTRAPOLATIONS = ("linear", "nearest", "error")


class TableRangeError(PlantStop, ValueError):
    """A query lies outside the breakpoints of a table whose extrapolation is "error"."""


def _range_error(name: str, input_name: str, x: float, low: float, high: float) -> TableRangeError:
    return TableRangeError(
        f"{name}: {input_name} {float(x)} is outside the table range [{low}, {high}]"
        " (extrapolation: error)"
    )


def _makima_slope(d_before2: float, d_before: float, d_after: float, d_after2: float) -> float:
    """Makima derivative at a breakpoint from the secants of the two segments on each side."""
    # Each side's secant is weighted by how much the secants on the other side vary.
    w_before = abs(d_after2 - d_after) + 0.5 * abs(d_after2 + d_after)
    w_after = abs(d_before - d_before2) + 0.5 * abs(d_before + d_before2)
    if w_before + w_after == 0.0:  # all four secants are zero (flat data)
        return 0.5 * (d_before + d_after)
    return (w_before * d_before + w_after * d_after) / (w_before + w_after)


def _padded_secants(xs, ys) -> list[float]:
    """Secants of each segment, with the two extrapolated secants makima adds at each end.

    Element j + 2 is the secant of segment j (from xs[j] to xs[j + 1]).
    """
    d = [(y1 - y0) / (x1 - x0) for x0, x1, y0, y1 in zip(xs, xs[1:], ys, ys[1:], strict=False)]
    left = 2.0 * d[0] - d[1]
    right = 2.0 * d[-1] - d[-2]
    return [2.0 * left - d[0], left, *d, right, 2.0 * right - d[-1]]


def _segment(n: int, k: int) -> int:
    """The segment that piece k of n breakpoints lies in (or, outside the range, extends)."""
    return min(max(k - 1, 0), n - 2)


def _window(n: int, k: int, smooth: bool) -> tuple[int, int]:
    """The slice [first, stop) of the n breakpoints that piece k depends on.

    The piece computed by `_piece` from just these points equals the piece of the whole table.
    """
    segment = _segment(n, k)
    if not smooth:
        return segment, segment + 2
    # The makima slope at a breakpoint depends on two segments on each side.
    return max(segment - 2, 0), min(segment + 4, n)


def _piece(xs, ys, k: int, smooth: bool, extrapolate_linearly: bool) -> tuple:
    """Piece k of the interpolant through (xs, ys), as (start, c0, c1, c2, c3)."""
    n = len(xs)
    segment = _segment(n, k)
    x0, x1, y0, y1 = xs[segment], xs[segment + 1], ys[segment], ys[segment + 1]
    if smooth:
        d = _padded_secants(xs, ys)
        secant = d[segment + 2]
        slope0 = _makima_slope(d[segment], d[segment + 1], secant, d[segment + 3])
        slope1 = _makima_slope(d[segment + 1], secant, d[segment + 3], d[segment + 4])
    else:
        secant = slope0 = slope1 = (y1 - y0) / (x1 - x0)
    if k == 0:
        return (x0, y0, slope0 if extrapolate_linearly else 0.0, 0.0, 0.0)
    if k == n:
        return (x1, y1, slope1 if extrapolate_linearly else 0.0, 0.0, 0.0)
    if not smooth:
        return (x0, y0, secant, 0.0, 0.0)
    # Cubic Hermite polynomial with end values y0, y1 and end slopes slope0, slope1.
    h = x1 - x0
    return (
        x0,
        y0,
        slope0,
        (3.0 * secant - 2.0 * slope0 - slope1) / h,
        (slope0 + slope1 - 2.0 * secant) / (h * h),
    )


def _pieces(xs, ys, smooth: bool, extrapolate_linearly: bool) -> tuple:
    """All len(xs) + 1 pieces of the interpolant through (xs, ys)."""
    pieces = []
    for k in range(len(xs) + 1):
        first, stop = _window(len(xs), k, smooth)
        pieces.append(
            _piece(xs[first:stop], ys[first:stop], k - first, smooth, extrapolate_linearly)
        )
    return tuple(pieces)


def _check_modes(interpolation: str, extrapolation: str, n_min: int) -> None:
    assert interpolation in INTERPOLATIONS, interpolation
    assert extrapolation in EXTRAPOLATIONS, extrapolation
    assert n_min >= (3 if interpolation == "smooth" else 2), n_min


class Table1D:
    """y(x) from breakpoints and values; units are the caller's."""

    def __init__(
        self,
        name: str,
        input_name: str,
        breakpoints,
        values,
        interpolation: str,
        extrapolation: str,
    ):
        """`name` names the table and `input_name` its input in TableRangeError messages."""
        xs = [float(x) for x in breakpoints]
        ys = [float(y) for y in values]
        assert len(xs) == len(ys)
        _check_modes(interpolation, extrapolation, len(xs))
        self.name = name
        self.input_name = input_name
        self.interpolation = interpolation
        self.extrapolation = extrapolation
        self._breakpoints = xs
        self._low, self._high = xs[0], xs[-1]
        self._range_checked = extrapolation == "error"
        self._pieces = _pieces(xs, ys, interpolation == "smooth", extrapolation == "linear")

    def __call__(self, x: float) -> float:
        if self._range_checked and not self._low <= x <= self._high:
            raise _range_error(self.name, self.input_name, x, self._low, self._high)
        start, c0, c1, c2, c3 = self._pieces[bisect_right(self._breakpoints, x)]
        u = x - start
        return c0 + u * (c1 + u * (c2 + u * c3))


class Table2D:
    """z(row_x, column_x) on a grid; units are the caller's.

    values[i][j] is the value at (row_breakpoints[i], column_breakpoints[j]); row-major.
    Evaluation is separable: each row is interpolated along the columns at column_x, then
    those row values are interpolated across the rows at row_x.
    """

    def __init__(
        self,
        name: str,
        row_input_name: str,
        column_input_name: str,
        row_breakpoints,
        column_breakpoints,
        values,
        interpolation: str,
        extrapolation: str,
    ):
        """`name` names the table and the input names its inputs in TableRangeError messages."""
        row_xs = [float(x) for x in row_breakpoints]
        column_xs = [float(x) for x in column_breakpoints]
        rows = [[float(z) for z in row] for row in values]
        assert len(rows) == len(row_xs) and all(len(row) == len(column_xs) for row in rows)
        _check_modes(interpolation, extrapolation, min(len(row_xs), len(column_xs)))
        self.name = name
        self.row_input_name = row_input_name
        self.column_input_name = column_input_name
        self.interpolation = interpolation
        self.extrapolation = extrapolation
        self._smooth = interpolation == "smooth"
        self._extrapolate_linearly = extrapolation == "linear"
        self._range_checked = extrapolation == "error"
        self._row_breakpoints = row_xs
        self._column_breakpoints = column_xs
        self._row_low, self._row_high = row_xs[0], row_xs[-1]
        self._column_low, self._column_high = column_xs[0], column_xs[-1]

        # Along the columns: for column piece k, its start and (c0, c1, c2, c3) of every row.
        row_pieces = [
            _pieces(column_xs, row, self._smooth, self._extrapolate_linearly) for row in rows
        ]
        self._column_pieces = tuple(
            (row_pieces[0][k][0], tuple(pieces[k][1:] for pieces in row_pieces))
            for k in range(len(column_xs) + 1)
        )
        # Across the rows: for row piece k, the rows it depends on and its index among them.
        self._row_windows = []
        for k in range(len(row_xs) + 1):
            first, stop = _window(len(row_xs), k, self._smooth)
            self._row_windows.append((first, stop, row_xs[first:stop], k - first))

    def __call__(self, row_x: float, column_x: float) -> float:
        if self._range_checked:
            if not self._row_low <= row_x <= self._row_high:
                raise _range_error(
                    self.name, self.row_input_name, row_x, self._row_low, self._row_high
                )
            if not self._column_low <= column_x <= self._column_high:
                raise _range_error(
                    self.name, self.column_input_name, column_x, self._column_low, self._column_high
                )
        start, row_coefficients = self._column_pieces[
            bisect_right(self._column_breakpoints, column_x)
        ]
        u = column_x - start
        first, stop, window_xs, k = self._row_windows[bisect_right(self._row_breakpoints, row_x)]
        row_values = [
            c0 + u * (c1 + u * (c2 + u * c3)) for c0, c1, c2, c3 in row_coefficients[first:stop]
        ]
        start, c0, c1, c2, c3 = _piece(
            window_xs, row_values, k, self._smooth, self._extrapolate_linearly
        )
        u = row_x - start
        return c0 + u * (c1 + u * (c2 + u * c3))
