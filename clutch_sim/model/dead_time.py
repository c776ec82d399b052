"""A pure delay of a piecewise-constant command, in whole plant steps."""

from collections import deque


class DeadTime:
    """The command as it arrives `delay_steps` plant steps after it was given. The output
    starts at 0 (the history before the first command is zero). `delay_steps` may change
    at any time: the commands not yet arrived take the new delay from when they were given."""

    def __init__(self, delay_steps: int):
        self.delay_steps = delay_steps
        self.output = 0.0
        self._step = 0  # steps advanced so far
        self._last_given = 0.0
        self._queue: deque[tuple[int, float]] = deque()  # (step it was given at, value)

    def give(self, value: float) -> None:
        """A command from the current step on."""
        if value == self._last_given:
            return
        self._last_given = value
        self._queue.append((self._step, value))

    def advance(self) -> float:
        """The output over the coming step; then one step on."""
        queue, arrived_by = self._queue, self._step - self.delay_steps
        while queue and queue[0][0] <= arrived_by:
            self.output = queue.popleft()[1]
        self._step += 1
        return self.output
