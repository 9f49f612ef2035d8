"""What a long collection or evaluation has done so far: a line per ended episode, and a bar over episodes.

``progress.jsonl`` in the output folder gets one JSON line per episode the moment it ends
(flushed and synced), so that an interrupted run loses no finished episode and a second
run with ``--resume`` does only the missing ones. The command's index is written from it.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

from tqdm import tqdm

from asr_common.errors import ConfigError

PROGRESS_FILE = 'progress.jsonl'


class ProgressLog:
    """The episodes a run in ``folder`` has ended, by id: each one's latest line (``error`` in it when it failed)."""

    def __init__(self, folder: Path, *, resume: bool) -> None:
        self.path = folder / PROGRESS_FILE
        self.lines: dict[str, dict] = {}
        if not resume:
            if self.path.exists():
                raise ConfigError(f"'{folder}' already holds the progress of an earlier run; give --resume to "
                                  'finish it, or choose another output.')
            return
        if self.path.exists():
            for text in self.path.read_text().splitlines():
                try:
                    line = json.loads(text)
                except json.JSONDecodeError:  # a line cut short when the run was killed: that episode runs again
                    continue
                if isinstance(line, dict) and isinstance(line.get('id'), str):
                    self.lines[line['id']] = line

    def succeeded(self) -> set[str]:
        """Ids of the episodes whose latest line is a success."""
        return {key for key, line in self.lines.items() if not line.get('error')}

    def append(self, line: dict) -> None:
        """Record an ended episode (``line['id']`` names it) at once, on disk."""
        self.lines[line['id']] = line
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with self.path.open('a') as handle:
            handle.write(json.dumps(line) + '\n')
            handle.flush()
            os.fsync(handle.fileno())


class EpisodeBar:
    """A tqdm bar over episodes with the episodes per minute of this run, its ETA and the failures so far."""

    def __init__(self, total: int, *, done: int = 0) -> None:
        self.bar = tqdm(total=total, initial=done, desc='episodes', unit='episode')
        self.start, self.ended, self.failed = time.monotonic(), 0, 0

    def update(self, *, failed: bool = False) -> None:
        self.ended += 1
        self.failed += failed
        minutes = max(time.monotonic() - self.start, 1e-6) / 60.0
        self.bar.set_postfix_str(f'{self.ended / minutes:.2f} episodes/min'
                                 + (f', {self.failed} failed' if self.failed else ''), refresh=False)
        self.bar.update()

    def close(self) -> None:
        self.bar.close()

    def __enter__(self) -> EpisodeBar:
        return self

    def __exit__(self, *_exc) -> None:
        self.close()
