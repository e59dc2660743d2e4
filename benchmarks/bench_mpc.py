"""Online MPC step-time benchmark (pendulum, N = 50); see ``frictionlab.benchmarks.mpc``."""

import sys

from frictionlab.benchmarks.mpc import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
