"""`python -m safeplan.sweep SWEEP.toml --out DIR ...`: the same as `safeplan sweep`."""
import sys

from .command import main

if __name__ == "__main__":
    sys.exit(main())
