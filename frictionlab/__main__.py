import sys

from frictionlab.cli import main

sys.exit(main())
