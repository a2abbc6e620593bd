"""``python -m uav_dmpc.topic``: the tool of uav_dmpc/cli/topic.py (the console script is ``topic``)."""
import sys

from .cli.topic import main

if __name__ == '__main__':
    sys.exit(main())
