"""The one error type of bag storage."""


class BagError(Exception):
    """A bag cannot be written, read or recovered; the message names the operation and the
    path."""
