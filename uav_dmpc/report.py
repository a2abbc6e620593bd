"""``python -m uav_dmpc.report``: the tool of uav_dmpc/cli/report.py (the console script is ``report``)."""
import sys

from . import exit_on_stop_while_importing

if __name__ == '__main__':
    exit_on_stop_while_importing('report')
from .cli.report import main  # noqa: E402  (after: a stop while it imports is a clean stop)

if __name__ == '__main__':
    sys.exit(main())
