"""The `quadgen` command's entry point (pyproject's [project.scripts]).

Its first line takes Ctrl-C in hand (`quadgen.ctrl_c.installed`), before NumPy, the extension or
the CLI is imported (`import quadgen` imports neither), so that a Ctrl-C at any moment of the
command's start stops it as one later does: one line, exit 130. Before that line only Python's
own start runs (the interpreter, `site`, the console script importing this module and
quadgen.ctrl_c: some 15 ms), where Python's handling holds: the process ends (-SIGINT) before
Python has installed its handler, else Python prints its KeyboardInterrupt.
"""

from __future__ import annotations

import os
import signal
import sys

from quadgen import ctrl_c


def main() -> int:
    ctrl_c.installed()
    try:
        from quadgen.cli import main as command

        code = command()
        sys.stdout.flush()  # here, where a reader gone is handled, not as Python exits (a report and exit 120)
        return code
    except KeyboardInterrupt:  # one no command reported (in the start; `study` reports its own)
        print("quadgen: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # stdout's reader is gone (`quadgen params crazyflie | head -1`): ended as SIGPIPE ends a program
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # what is left unwritten goes nowhere at exit
        return 128 + signal.SIGPIPE
    finally:
        ctrl_c.ended()
