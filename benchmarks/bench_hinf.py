"""H∞ synthesis benchmark (LMI vs Riccati vs SLICOT); see ``frictionlab.benchmarks.hinf``."""

import sys

from frictionlab.benchmarks.hinf import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
