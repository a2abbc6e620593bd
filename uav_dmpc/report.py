"""``python -m uav_dmpc.report``: the tool of uav_dmpc/cli/report.py (the console script is ``report``)."""
import sys

from .cli.report import main

if __name__ == '__main__':
    sys.exit(main())
