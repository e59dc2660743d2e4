"""lmi_design package."""

__all__: list[str] = []
