"""Min/max decimation of long series for drawing, as log viewers do: the time span is cut
into a fixed number of columns (one per pixel column of the figure), and of each signal only
the minimum and the maximum of each column are kept, where they occurred. A line through
those points covers every sample's value, so a one-sample spike or a short lock still shows
however long the run, and the figure costs at most two points per column."""

import numpy as np


class _ColumnExtremes:
    """One signal's minimum and maximum per column, with the time each first occurred
    (NaN times: the column has no value of the signal yet)."""

    def __init__(self, columns: int):
        self.min_value = np.full(columns, np.nan)
        self.min_time_s = np.full(columns, np.nan)
        self.max_value = np.full(columns, np.nan)
        self.max_time_s = np.full(columns, np.nan)

    def merge(self, columns: np.ndarray, time_s: np.ndarray, value: np.ndarray,
              smallest: bool) -> None:
        """A block's extremes of distinct columns; on a tie the earlier (stored) one stays."""
        stored_value, stored_time_s = ((self.min_value, self.min_time_s) if smallest
                                       else (self.max_value, self.max_time_s))
        old = stored_value[columns]
        better = np.isnan(old) | ((value < old) if smallest else (value > old))
        stored_value[columns[better]] = value[better]
        stored_time_s[columns[better]] = time_s[better]


class _Block:
    """A block of samples cut into its runs of samples that fall in the same column."""

    def __init__(self, columns: np.ndarray):
        self.starts = np.flatnonzero(np.r_[True, columns[1:] != columns[:-1]])
        self.lengths = np.diff(np.r_[self.starts, columns.size])
        self.columns = columns[self.starts]
        self.segment_of_sample = np.repeat(np.arange(self.starts.size), self.lengths)

    def first_extremes(self, value: np.ndarray, smallest: bool) -> tuple[np.ndarray, np.ndarray]:
        """Per segment with a value (NaN ignored): its segment index and the sample index of
        the first occurrence of its extreme."""
        reduce = np.fmin if smallest else np.fmax  # fmin/fmax skip NaN
        extreme = reduce.reduceat(value, self.starts)
        hits = np.flatnonzero(value == np.repeat(extreme, self.lengths))  # NaN never equal
        segments = self.segment_of_sample[hits]
        first = np.diff(segments, prepend=-1) != 0  # (none if every value is NaN)
        return segments[first], hits[first]


class MinMaxDecimator:
    """Per column of a fixed time grid, the min and max of each signal (where they occur)."""

    def __init__(self, start_s: float, end_s: float, columns: int = 2000):
        if columns < 1:
            raise ValueError(f"columns must be at least 1, not {columns}")
        self.start_s, self.end_s, self.columns = float(start_s), float(end_s), columns
        self._extremes: dict[str, _ColumnExtremes] = {}

    @property
    def names(self) -> tuple[str, ...]:
        """The signals seen, in the order they first came."""
        return tuple(self._extremes)

    def add(self, time_s: np.ndarray, values: dict[str, np.ndarray]) -> None:
        """One block of samples in time order (successive blocks continue each other); float64
        arrays of time_s's length; NaN ignored; a time outside [start_s, end_s] goes to the
        first/last column."""
        time_s = np.asarray(time_s, dtype=np.float64)
        if time_s.size == 0:
            return
        block = _Block(self._columns_of(time_s))
        for name, signal in values.items():
            signal = np.asarray(signal, dtype=np.float64)
            if signal.shape != time_s.shape:
                raise ValueError(f"signal {name}: {signal.size} values for {time_s.size} "
                                 "times")
            extremes = self._extremes.setdefault(name, _ColumnExtremes(self.columns))
            for smallest in (True, False):
                segments, samples = block.first_extremes(signal, smallest)
                extremes.merge(block.columns[segments], time_s[samples], signal[samples],
                               smallest)

    def series(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(time_s, value) to draw as a line: per non-empty column its min and max, in the
        order they occurred, at the times they occurred (a column whose min==max gives one
        point)."""
        extremes = self._extremes[name]
        filled = ~np.isnan(extremes.min_time_s)
        min_t, max_t = extremes.min_time_s[filled], extremes.max_time_s[filled]
        min_v, max_v = extremes.min_value[filled], extremes.max_value[filled]
        min_first = min_t <= max_t
        time_s = np.column_stack([np.where(min_first, min_t, max_t),
                                  np.where(min_first, max_t, min_t)]).ravel()
        value = np.column_stack([np.where(min_first, min_v, max_v),
                                 np.where(min_first, max_v, min_v)]).ravel()
        keep = np.column_stack([np.ones(min_v.size, dtype=bool), min_v != max_v]).ravel()
        return time_s[keep], value[keep]

    def _columns_of(self, time_s: np.ndarray) -> np.ndarray:
        span_s = self.end_s - self.start_s
        if span_s <= 0.0:  # a single instant: everything in the one column
            return np.zeros(time_s.size, dtype=np.int64)
        position = np.floor((time_s - self.start_s) * (self.columns / span_s))
        return np.clip(position, 0, self.columns - 1).astype(np.int64)
