"""The lockstep loop: the plant stands still and the node ticks only in answer to ~/step, or
in the triggered mode to a message on its trigger topic (in their callbacks); in between,
the loop serves the executor and writes the bag."""

SPIN_TIMEOUT_S = 0.1  # how soon a stop request is noticed while nothing arrives


class LockstepLoop:
    def __init__(self, node, executor):
        self.node, self.executor = node, executor

    def run(self, keep_running) -> None:
        recorder = self.node.recorder
        while keep_running():
            self.executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)
            if recorder is not None:
                recorder.write_pending()
