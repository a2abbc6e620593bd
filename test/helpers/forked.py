"""A module for the fork server's tests, run as ``python -m helpers.forked MODE ...`` or forked.

print ARGS...: prints its argv and its environment variable FORKED_VALUE, exits 0;
exit N: exits with code N; raise: raises; sleep: sleeps until signalled.
"""
import os
import sys
import time


def main(args=None):
    argv = sys.argv[1:] if args is None else args
    mode = argv[0]
    if mode == 'print':
        print('argv', argv[1:], 'value', os.environ.get('FORKED_VALUE'), 'sid', os.getsid(0) == os.getpid(),
              flush=True)
        return 0
    if mode == 'exit':
        return int(argv[1])
    if mode == 'raise':
        raise RuntimeError('raised in the child')
    print('sleeping', flush=True)
    while True:
        time.sleep(1.0)


if __name__ == '__main__':
    raise SystemExit(main())
