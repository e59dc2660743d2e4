"""Study throughput benchmark; see ``frictionlab.benchmarks.study``."""

import sys

from frictionlab.benchmarks.study import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
