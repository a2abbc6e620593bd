"""``python -m uav_dmpc.export``: the tool of uav_dmpc/cli/export.py (the console script is ``export``)."""
import sys

from .cli.export import main

if __name__ == '__main__':
    sys.exit(main())
