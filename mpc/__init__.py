"""mpc package."""

__all__: list[str] = []
