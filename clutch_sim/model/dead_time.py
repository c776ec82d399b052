"""A pure delay of a piecewise-constant command, in whole plant steps."""

from collections import deque


class DeadTime:
    """The command as it arrives `delay_steps` plant steps after it was given. The output
    starts at 0 (the history before the first command is zero)."""

    def __init__(self, delay_steps: int):
        self.delay_steps = delay_steps
        self.output = 0.0
        self._step = 0  # steps advanced so far
        self._last_given = 0.0
        self._queue: deque[tuple[int, float]] = deque()  # (step it takes effect, value)

    def give(self, value: float) -> None:
        """A command from the current step on."""
        if value == self._last_given:
            return
        self._last_given = value
        due = self._step + self.delay_steps
        queue = self._queue
        while queue and queue[-1][0] >= due:  # a shorter delay set live overtakes them
            queue.pop()
        queue.append((due, value))

    def advance(self) -> float:
        """The output over the coming step; then one step on."""
        queue = self._queue
        while queue and queue[0][0] <= self._step:
            self.output = queue.popleft()[1]
        self._step += 1
        return self.output
