"""What every command-line tool of uav_dmpc shares: errors as messages, Ctrl-C as exit 130."""
import functools
import sys
from datetime import datetime, timezone

from .core.errors import ConfigError


def default_run_dir(kind):
    return f'runs/{datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")}-{kind}'


def guarded(prog):
    """Wrap a main(): a ConfigError or bad input prints one line and exits 2; Ctrl-C exits 130."""
    def wrap(fn):
        @functools.wraps(fn)
        def inner(*args, **kwargs):
            try:
                return fn(*args, **kwargs)
            except ConfigError as exc:
                print(f'{prog}: error: {exc}', file=sys.stderr)
                return 2
            except KeyboardInterrupt:
                print(f'{prog}: interrupted', file=sys.stderr)
                return 130
        return inner
    return wrap
