"""``python -m uav_dmpc.reproduce``: the tool of uav_dmpc/cli/reproduce.py (the console script is ``reproduce``)."""
import sys

from .cli.reproduce import main

if __name__ == '__main__':
    sys.exit(main())
