"""A wall clock for the pacing tests: it moves only when told."""


class Wall:
    """A wall clock that moves only when told."""

    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now
