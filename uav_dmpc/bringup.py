"""``python -m uav_dmpc.bringup``: the tool of uav_dmpc/cli/bringup.py (the console script is ``bringup``)."""
import sys

from .cli.bringup import main

if __name__ == '__main__':
    sys.exit(main())
