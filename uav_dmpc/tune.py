"""``python -m uav_dmpc.tune``: the tool of uav_dmpc/cli/tune.py (the console script is ``tune``)."""
import sys

from . import exit_on_stop_while_importing

if __name__ == '__main__':
    exit_on_stop_while_importing('tune')
from .cli.tune import main  # noqa: E402  (after: a stop while it imports is a clean stop)

if __name__ == '__main__':
    sys.exit(main())
