"""The `safeplan` command line."""
import sys


def main(argv=None) -> int:
    print("safeplan: no commands yet", file=sys.stderr)
    return 0
