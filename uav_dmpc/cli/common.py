"""What every command-line tool of uav_dmpc shares.

One wrapper from errors to exit codes, an argument parser whose errors are one line, and
the options several tools take.

Exit codes (``core.errors``): 0 success, 1 the run failed, 2 bad input (configuration,
arguments, paths), 128 + N when stopped by signal N (130 Ctrl-C, 143 SIGTERM).
"""
from __future__ import annotations

import argparse
import functools
import signal
import sys
from collections.abc import Callable, Sequence
from types import FrameType
from typing import Any, NoReturn

from ..core.errors import EXIT_SIGNAL_BASE, InputError, UavDmpcError

Main = Callable[[argparse.Namespace], int]


STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Terminated(KeyboardInterrupt):
    """Ctrl-C or SIGTERM, raised like Ctrl-C so every clean-up path for Ctrl-C runs."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


# The stop signals received. A handler's exception can be lost: CasADi runs Python's signal
# handlers inside a solve and, inside its QP solver, takes the exception for a failed QP step.
_received: list[int] = []


def _on_stop_signal(signum: int, _frame: FrameType | None) -> None:
    _received.append(signum)
    raise Terminated(signum)


def raise_if_stopped() -> None:
    """Raise the stop again if a signal came and its exception was lost in C code; call it between steps."""
    if _received:
        raise Terminated(_received[-1])


def say(line: str) -> None:
    """A progress line of a long tool, and between its steps the check for a swallowed stop signal."""
    print(line, flush=True)
    raise_if_stopped()


def tick_text(k: int, ticks: int, e11: float, e12: float, e2: float, e3: float) -> str:
    """'tick k/K  E1,1 ...  E3 ...': how every tool shows a run's tick."""
    return f'tick {k}/{ticks}  E1,1 {e11:.3f}  E1,2 {e12:.3f}  E2 {e2:.3f}  E3 {e3:.3f}'


class Progress:
    """The one progress renderer of the tools: a live line on a terminal (stderr) saying what a long tool does.

    One line rewritten in place, so a log or a pipe gets only the tool's results; a run's ticks
    show as a bar. ``logged``: when not on a terminal, print a run's tick every tenth of the run
    on stdout instead (bringup's log of a run in CI). Between updates it checks for a stop
    signal that C code swallowed.
    """

    def __init__(self, enabled: bool | None = None, logged: bool = False) -> None:
        self.live = sys.stderr.isatty() if enabled is None else enabled
        self.logged = logged and not sys.stderr.isatty() and enabled is not False
        self.shown = False
        self.last_logged = -1

    def run_tick(self, k: int, ticks: int, e11: float, e12: float, e2: float, e3: float) -> None:
        """Tick k of a run of ``ticks``: a bar on a terminal, else (``logged``) a line every tenth of the run."""
        text = tick_text(k, ticks, e11, e12, e2, e3)
        if self.live:
            done = int(30 * (k + 1) / (ticks + 1))
            self.update(f'[{"#" * done}{"." * (30 - done)}] {text}')
            return
        if self.logged and (k == ticks or k - self.last_logged >= max(1, ticks // 10)):
            print(text, flush=True)
            self.last_logged = k
        raise_if_stopped()

    def update(self, text: str) -> None:
        if self.live:
            print(f'\r{text[:150]:<150}', end='', file=sys.stderr, flush=True)
            self.shown = True
        raise_if_stopped()

    def ticks(self, label: str, ticks: int) -> Callable[[int, Any, Any], None]:
        """An ``on_tick(k, plans, metrics)`` of the simulator that shows ``label`` and the tick."""
        def on_tick(k: int, _plans: Any, value: Any) -> None:
            self.update(f'{label}: tick {k}/{ticks}  E1,2 {value.position_matching:.3f}  E3 {value.safety:.3f}')
        return on_tick

    def sim_ticks(self, ticks: int) -> Callable[[int, Any, Any], None]:
        """An ``on_tick(k, plans, metrics)`` of the simulator that shows the run's bar."""
        def on_tick(k: int, _plans: Any, v: Any) -> None:
            self.run_tick(k, ticks, v.velocity_consistency, v.position_matching, v.communication_equilibrium,
                          v.safety)
        return on_tick

    def end(self) -> None:
        """Clear the line (the next output starts on a clean line)."""
        if self.shown:
            print(f'\r{"":<150}\r', end='', file=sys.stderr, flush=True)
            self.shown = False

    def say(self, line: str) -> None:
        """``say(line)`` of a tool, the live line cleared first (a log callback of the libraries)."""
        self.end()
        say(line)


def signal_exit_code(exc: KeyboardInterrupt) -> int:
    """128 + N for the signal that stopped the tool (Ctrl-C is SIGINT, 2)."""
    if isinstance(exc, Terminated):
        return EXIT_SIGNAL_BASE + exc.signum
    return EXIT_SIGNAL_BASE + (_received[-1] if _received else signal.SIGINT)


class ArgumentParser(argparse.ArgumentParser):
    """argparse whose errors are a one-line InputError (exit 2) instead of usage text and SystemExit."""

    def error(self, message: str) -> NoReturn:
        raise InputError(f'{message} (see {self.prog} --help)')


def parser(prog: str, doc: str | None) -> ArgumentParser:
    """The tool's parser; the description is the second paragraph of its module docstring."""
    parts = (doc or '').split('\n\n')
    return ArgumentParser(prog=prog, description=parts[1] if len(parts) > 1 else parts[0],
                          formatter_class=argparse.RawDescriptionHelpFormatter)


def add_table(ap: argparse.ArgumentParser, option: str, table: Callable[[], str], help: str) -> None:
    """``option`` prints ``table()`` and exits, like --version: before the tool's positional arguments are asked for."""
    class PrintTable(argparse.Action):
        def __init__(self, option_strings: list[str], dest: str, **kwargs: object) -> None:
            super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, help=help)

        def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: object,
                     option_string: str | None = None) -> None:
            print(table(), end='')
            parser.exit(0)
    ap.add_argument(option, action=PrintTable)


def add_config(ap: argparse.ArgumentParser) -> None:
    ap.add_argument('config', help='YAML configuration: a path, or a name of the installed configurations '
                                   '(paper.yaml, scenarios/scenario2.yaml, ...)')


def add_run_length(ap: argparse.ArgumentParser, what: str = 'fly') -> None:
    ap.add_argument('--ticks', '--steps', dest='ticks', type=int, default=None, metavar='K',
                    help=f'{what} ticks 0..K (default: the configured run length; --steps is an alias)')


def add_lambda(ap: argparse.ArgumentParser) -> None:
    ap.add_argument('--lambda', dest='weight', type=float, default=None, metavar='L',
                    help='obstacle weight lambda_{i,1} of eq. (10) (default: the configured one)')


def add_scheme(ap: argparse.ArgumentParser) -> None:
    ap.add_argument('--scheme', default=None, metavar='SCHEME',
                    help='the DMPC scheme, paper or relay (default: mpc.scheme of the configuration)')


def add_engage(ap: argparse.ArgumentParser) -> None:
    """--initial-state and --constraints: where the vehicles are at tick 0, and how the local problem takes it."""
    ap.add_argument('--initial-state', action='append', default=[], metavar='ID=PX,PY,PZ,VX,VY,VZ',
                    help='UAV ID starts at this state x_i(0) (m, m/s), whatever the bands say; repeatable')
    ap.add_argument('--constraints', choices=('soft', 'hard'), default=None,
                    help='the state and safety constraints: soft (always a solution) or hard (the paper\'s '
                         'problem); default: mpc.constraints of the configuration')


def initial_states(values: Sequence[str]) -> dict[int, list[float]]:
    """The --initial-state arguments as {uav id: [px, py, pz, vx, vy, vz]}; InputError if malformed."""
    out: dict[int, list[float]] = {}
    for text in values:
        uav, sep, numbers = text.partition('=')
        try:
            state = [float(x) for x in numbers.split(',')]
            uav_id = int(uav)
        except ValueError:
            state, uav_id = [], -1
        if not sep or len(state) != 6 or uav_id < 1:
            raise InputError(f'--initial-state takes ID=PX,PY,PZ,VX,VY,VZ (a tracking UAV id >= 1 and 6 numbers), '
                             f'got {text!r}')
        out[uav_id] = state
    return out


def uav_values(items: list[str], option: str, cast: type) -> dict[int, Any]:
    """``['3:0.06', ...]`` of a testing option as {uav: value}."""
    out = {}
    for item in items:
        try:
            uav, value = item.split(':')
            out[int(uav)] = cast(value)
        except ValueError:
            raise InputError(f'{option} takes UAV:VALUE, got {item!r}') from None
    return out


def positive(name: str, value: float) -> float:
    if not value > 0:
        raise InputError(f'{name} must be > 0, got {value:g}')
    return value


def tool(prog: str, doc: str | None, build: Callable[[ArgumentParser], None]) -> Callable[[Main], Callable[..., int]]:
    """Turn ``run(ns) -> int`` into the tool's ``main(args=None) -> int``.

    ``build`` adds the tool's arguments to its parser. Every UavDmpcError becomes one line
    ``prog: error: ...`` on stderr and its exit code; Ctrl-C and SIGTERM become 130 and 143, also
    when the signal's exception was lost in C code and another error came out instead.
    """
    def wrap(run: Main) -> Callable[..., int]:
        @functools.wraps(run)
        def main(args: Sequence[str] | None = None) -> int:
            previous = {s: signal.signal(s, _on_stop_signal) for s in STOP_SIGNALS}
            _received.clear()
            try:
                ap = parser(prog, doc)
                build(ap)
                return run(ap.parse_args(sys.argv[1:] if args is None else list(args)))
            except UavDmpcError as exc:
                print(f'{prog}: error: {exc}', file=sys.stderr)
                return exc.exit_code
            except KeyboardInterrupt as exc:
                code = signal_exit_code(exc)
                print(f'{prog}: stopped by {signal.Signals(code - EXIT_SIGNAL_BASE).name}', file=sys.stderr)
                return code
            except Exception:
                if not _received:
                    raise
                # the stop's exception was lost in C code and another error took its place (CasADi,
                # interrupted in a numeric call, tried its symbolic overload): it is the stop
                print(f'{prog}: stopped by {signal.Signals(_received[-1]).name}', file=sys.stderr)
                return EXIT_SIGNAL_BASE + _received[-1]
            finally:
                for s, handler in previous.items():
                    signal.signal(s, handler)
        return main
    return wrap
