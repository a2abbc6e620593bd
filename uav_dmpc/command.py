"""``python -m uav_dmpc.command``: the tool of uav_dmpc/cli/command.py (the console script is ``command``)."""
import sys

from .cli.command import main

if __name__ == '__main__':
    sys.exit(main())
