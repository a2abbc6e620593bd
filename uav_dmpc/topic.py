"""``python -m uav_dmpc.topic``: the tool of uav_dmpc/cli/topic.py (the console script is ``topic``)."""
import sys

from . import exit_on_stop_while_importing

if __name__ == '__main__':
    exit_on_stop_while_importing('topic')
from .cli.topic import main  # noqa: E402  (after: a stop while it imports is a clean stop)

if __name__ == '__main__':
    sys.exit(main())
