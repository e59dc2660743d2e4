"""frictionlab application layer: the CLI, the papers' reproductions, the report.

The core packages (``plants``, ``lmi_design``, ``mpc``, ``controllers``, ``hw_io``, ``viz``) never
import this package.
"""

__version__ = "0.1.0"
__all__ = ["__version__"]
