"""``python -m uav_dmpc.replay``: the tool of uav_dmpc/cli/replay.py (the console script is ``replay``)."""
import sys

from . import exit_on_stop_while_importing

if __name__ == '__main__':
    exit_on_stop_while_importing('replay')
from .cli.replay import main  # noqa: E402  (after: a stop while it imports is a clean stop)

if __name__ == '__main__':
    sys.exit(main())
