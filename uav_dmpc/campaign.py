"""``python -m uav_dmpc.campaign``: the tool of uav_dmpc/cli/campaign.py (the console script is ``campaign``)."""
import sys

from .cli.campaign import main

if __name__ == '__main__':
    sys.exit(main())
