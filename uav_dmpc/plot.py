"""``python -m uav_dmpc.plot``: the tool of uav_dmpc/cli/plot.py (the console script is ``plot``)."""
import sys

from . import exit_on_stop_while_importing

if __name__ == '__main__':
    exit_on_stop_while_importing('plot')
from .cli.plot import main  # noqa: E402  (after: a stop while it imports is a clean stop)

if __name__ == '__main__':
    sys.exit(main())
