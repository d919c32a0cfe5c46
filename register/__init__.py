"""register stage (see README)."""

__all__: list[str] = []
