"""The engine's errors: a full table, a state gone unstable."""


class CapacityError(RuntimeError):
    """A fixed-capacity table is full."""


class InstabilityError(RuntimeError):
    """The state became NaN or infinite; members: the ensemble members it happened in
    (tidem.engine.ensemble; [0] for a one-sample scene)."""

    def __init__(self, message: str, members: list[int]):
        super().__init__(message)
        self.members = members
