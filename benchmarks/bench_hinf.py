"""H∞ synthesis benchmark (LMI vs Riccati vs SLICOT); see ``frictionlab.benchmarks.hinf``.

``python benchmarks/bench_hinf.py [--json] [--discrete | --discrete-only]``: the discrete-time
section (``frictionlab.benchmarks.hinf_discrete``) is opt-in.
"""

import sys

from frictionlab.benchmarks.hinf import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
