"""``python -m uav_dmpc.plot``: the tool of uav_dmpc/cli/plot.py (the console script is ``plot``)."""
import sys

from .cli.plot import main

if __name__ == '__main__':
    sys.exit(main())
