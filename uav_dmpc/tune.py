"""``python -m uav_dmpc.tune``: the tool of uav_dmpc/cli/tune.py (the console script is ``tune``)."""
import sys

from .cli.tune import main

if __name__ == '__main__':
    sys.exit(main())
