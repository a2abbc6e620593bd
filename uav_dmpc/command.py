"""``python -m uav_dmpc.command``: the tool of uav_dmpc/cli/command.py (the console script is ``command``)."""
import sys

from . import exit_on_stop_while_importing

if __name__ == '__main__':
    exit_on_stop_while_importing('command')
from .cli.command import main  # noqa: E402  (after: a stop while it imports is a clean stop)

if __name__ == '__main__':
    sys.exit(main())
