"""``python -m uav_dmpc.campaign``: the tool of uav_dmpc/cli/campaign.py (the console script is ``campaign``)."""
import sys

from . import exit_on_stop_while_importing

if __name__ == '__main__':
    exit_on_stop_while_importing('campaign')
from .cli.campaign import main  # noqa: E402  (after: a stop while it imports is a clean stop)

if __name__ == '__main__':
    sys.exit(main())
