"""What every command does with a bad file or argument: one sentence on stderr, exit code 2, nothing lost.

Work that ran and partly failed (``EpisodesFailed``) exits with 1, Ctrl-C with 130, each with one sentence.
"""

from __future__ import annotations

import sys
from typing import Callable

from asr_common.errors import AsrError, EpisodesFailed


def run_command(prog: str, work: Callable[[], object]) -> int:
    """Run a command's ``work``; 0 when it is done, 2 with one sentence when its input was bad."""
    try:
        work()
    except EpisodesFailed as exc:
        print(f'{prog}: {exc}', file=sys.stderr)
        return 1
    except KeyboardInterrupt as exc:  # a command may say what was kept, as the interrupt's message
        print(f'{prog}: {exc.args[0] if exc.args else "interrupted."}', file=sys.stderr)
        return 130
    except (AsrError, ValueError) as exc:
        print(f'{prog}: {exc}', file=sys.stderr)
        return 2
    except OSError as exc:
        print(f'{prog}: cannot write {exc.filename}: {exc.strerror}.', file=sys.stderr)
        return 2
    return 0
