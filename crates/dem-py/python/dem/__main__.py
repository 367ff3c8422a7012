"""`python -m dem plot RUN.h5 [-o PNG]`: energies, contacts and maximum overlap against time."""
import sys

from ._plot import main

if __name__ == "__main__":
    args = sys.argv[1:]
    if not args or args[0] != "plot":
        print("usage: python -m dem plot RUN.h5 [-o PNG]", file=sys.stderr)
        sys.exit(2)
    sys.exit(main(args[1:]))
