"""The engine's errors: a full table, a state gone unstable."""


class CapacityError(RuntimeError):
    """A fixed-capacity table is full."""


class InstabilityError(RuntimeError):
    """The state became NaN or infinite."""
