"""viz package."""

__all__: list[str] = []
