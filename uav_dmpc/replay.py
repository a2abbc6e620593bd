"""``python -m uav_dmpc.replay``: the tool of uav_dmpc/cli/replay.py (the console script is ``replay``)."""
import sys

from .cli.replay import main

if __name__ == '__main__':
    sys.exit(main())
