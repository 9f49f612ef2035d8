"""The compiled compositor's build folder after a process died in it: no later load may wait for ever.

torch's builder guards each load with a lock file; a process killed while holding it
(a worker terminated at Ctrl-C, a node killed while starting) left it behind, and every
mapper started after it waited on it, for ever: a CI run spent 70 minutes so. Each case
loads in a fresh interpreter, so that a hang ends the test instead of the suite.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

from torch.utils import cpp_extension

from asr_mapping import native

HANG = 300  # seconds: a guard against the old endless wait, far above a load's few seconds
LOAD = 'from asr_mapping import native; print(native.available())'


def load_in_a_new_process(extensions: Path, **environment: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-c', LOAD], capture_output=True, text=True, timeout=HANG, check=False,
                          env={**os.environ, 'TORCH_EXTENSIONS_DIR': str(extensions), **environment})


def built_library() -> Path:
    """The library the set-up built for this checkout."""
    name = native._name()
    library = Path(cpp_extension._get_build_directory(name, verbose=False)) / f'{name}.so'
    assert library.exists(), 'scripts/setup.sh builds the native rasteriser'
    return library


def test_a_lock_file_left_by_a_killed_process_does_not_stop_a_later_load(tmp_path) -> None:
    library = built_library()
    folder = tmp_path / library.parent.name
    folder.mkdir()
    shutil.copy2(library, folder / library.name)
    (folder / 'lock').touch()  # what a process killed inside torch's builder leaves

    loaded = load_in_a_new_process(tmp_path)

    assert loaded.returncode == 0, loaded.stderr
    assert loaded.stdout.strip() == 'True'
    assert 'compiling' not in loaded.stderr  # the built library is taken as it is


def test_a_build_killed_mid_way_is_started_again_and_its_broken_library_never_loaded(tmp_path) -> None:
    folder = tmp_path / built_library().parent.name
    folder.mkdir()
    (folder / 'lock').touch()
    (folder / f'{folder.name}.so').write_bytes(b'\x7fELF cut short by a kill')

    # Without a compiler the new build fails at once and says why; with one it would take a minute.
    loaded = load_in_a_new_process(tmp_path, CXX=str(tmp_path / 'no-such-compiler'))

    assert loaded.returncode == 0, loaded.stderr
    assert loaded.stdout.strip() == 'False'
    assert 'compiling the native rasteriser' in loaded.stderr
    assert 'the native rasteriser could not be built' in loaded.stderr
    assert not (folder / f'{folder.name}.so').exists()
    assert not (folder / 'lock').exists()  # torch's builder took and released its own lock
