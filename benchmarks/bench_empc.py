"""Explicit MPC benchmark (pendulum, N = 10); see ``frictionlab.benchmarks.empc``."""

import sys

from frictionlab.benchmarks.empc import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
