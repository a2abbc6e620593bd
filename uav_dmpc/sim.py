"""``python -m uav_dmpc.sim``: the tool of uav_dmpc/cli/sim.py (the console script is ``sim``)."""
import sys

from .cli.sim import main

if __name__ == '__main__':
    sys.exit(main())
