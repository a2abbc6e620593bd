"""``python -m uav_dmpc.evaluate``: the tool of uav_dmpc/cli/evaluate.py (the console script is ``evaluate``)."""
import sys

from .cli.evaluate import main

if __name__ == '__main__':
    sys.exit(main())
