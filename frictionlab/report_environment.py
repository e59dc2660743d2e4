"""The environment a report was produced in: date, machine, Python and package versions."""

from __future__ import annotations

import datetime as dt
import importlib.metadata
import os
import platform
import sys
from dataclasses import dataclass

#: Distributions whose versions decide the numbers (solvers) or the pictures.
PACKAGES = (
    "frictionlab",
    "numpy",
    "scipy",
    "control",
    "slycot",
    "cvxpy",
    "clarabel",
    "osqp",
    "daqp",
    "meshcat",
    "pyserial",
    "matplotlib",
)


@dataclass(frozen=True)
class Environment:
    """Where and with what a report was made.

    Attributes
    ----------
    date_utc : str
        ISO 8601 time of generation (UTC, seconds).
    python : str
        Interpreter version and implementation.
    platform : str
        OS and kernel.
    machine : str
        CPU architecture and processor string.
    cpu_count : int
        Logical CPUs.
    packages : dict of str to str
        Installed version of each of :data:`PACKAGES` (``"not installed"`` if absent).
    """

    date_utc: str
    python: str
    platform: str
    machine: str
    cpu_count: int
    packages: dict[str, str]

    def as_dict(self) -> dict[str, object]:
        """JSON-ready form."""
        return {
            "date_utc": self.date_utc,
            "python": self.python,
            "platform": self.platform,
            "machine": self.machine,
            "cpu_count": self.cpu_count,
            "packages": dict(self.packages),
        }


def package_version(name: str) -> str:
    """Installed version of distribution ``name``, or ``"not installed"``."""
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def capture_environment(packages: tuple[str, ...] = PACKAGES) -> Environment:
    """Describe the running interpreter and machine."""
    processor = platform.processor() or "unknown processor"
    return Environment(
        date_utc=dt.datetime.now(dt.UTC).replace(microsecond=0).isoformat(),
        python=f"{platform.python_implementation()} {sys.version.split()[0]}",
        platform=platform.platform(),
        machine=f"{platform.machine()} ({processor})",
        cpu_count=os.cpu_count() or 1,
        packages={name: package_version(name) for name in packages},
    )
