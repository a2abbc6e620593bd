"""``python -m uav_dmpc.stability``: the tool of uav_dmpc/cli/stability.py (the console script is ``stability``)."""
import sys

from .cli.stability import main

if __name__ == '__main__':
    sys.exit(main())
