"""``python -m uav_dmpc.bringup``: the tool of uav_dmpc/cli/bringup.py (the console script is ``bringup``)."""
import sys

from . import exit_on_stop_while_importing

if __name__ == '__main__':
    exit_on_stop_while_importing('bringup')
from .cli.bringup import main  # noqa: E402  (after: a stop while it imports is a clean stop)

if __name__ == '__main__':
    sys.exit(main())
