"""``python -m uav_dmpc.reproduce``: the tool of uav_dmpc/cli/reproduce.py (the console script is ``reproduce``)."""
import sys

from . import exit_on_stop_while_importing

if __name__ == '__main__':
    exit_on_stop_while_importing('reproduce')
from .cli.reproduce import main  # noqa: E402  (after: a stop while it imports is a clean stop)

if __name__ == '__main__':
    sys.exit(main())
