"""``python -m uav_dmpc.export``: the tool of uav_dmpc/cli/export.py (the console script is ``export``)."""
import sys

from . import exit_on_stop_while_importing

if __name__ == '__main__':
    exit_on_stop_while_importing('export')
from .cli.export import main  # noqa: E402  (after: a stop while it imports is a clean stop)

if __name__ == '__main__':
    sys.exit(main())
