"""``python -m uav_dmpc.sim``: the tool of uav_dmpc/cli/sim.py (the console script is ``sim``)."""
import sys

from . import exit_on_stop_while_importing

if __name__ == '__main__':
    exit_on_stop_while_importing('sim')
from .cli.sim import main  # noqa: E402  (after: a stop while it imports is a clean stop)

if __name__ == '__main__':
    sys.exit(main())
