"""``python -m uav_dmpc.stability``: the tool of uav_dmpc/cli/stability.py (the console script is ``stability``)."""
import sys

from . import exit_on_stop_while_importing

if __name__ == '__main__':
    exit_on_stop_while_importing('stability')
from .cli.stability import main  # noqa: E402  (after: a stop while it imports is a clean stop)

if __name__ == '__main__':
    sys.exit(main())
