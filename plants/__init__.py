"""plants package."""

__all__: list[str] = []
