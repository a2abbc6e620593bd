"""``python -m uav_dmpc.evaluate``: the tool of uav_dmpc/cli/evaluate.py (the console script is ``evaluate``)."""
import sys

from . import exit_on_stop_while_importing

if __name__ == '__main__':
    exit_on_stop_while_importing('evaluate')
from .cli.evaluate import main  # noqa: E402  (after: a stop while it imports is a clean stop)

if __name__ == '__main__':
    sys.exit(main())
