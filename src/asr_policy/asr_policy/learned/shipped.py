"""Where the shipped model files of the learned policy are: ``share/asr_policy/checkpoints/<method>.pt``."""

from __future__ import annotations

from pathlib import Path

from asr_common.launch_substitutions import package_share

SHIPPED_MODEL = 'learned.pt'  # the full model, which a learned policy without a model file runs


def shipped_checkpoints() -> Path:
    """The package's checkpoints folder: installed in its share folder, else beside the (symlinked) sources.

    An installed folder without a model file (a build from before the models were added)
    does not hide the sources' models.
    """
    installed = package_share('asr_policy') / 'checkpoints'
    return installed if any(installed.glob('*.pt')) else Path(__file__).resolve().parents[2] / 'checkpoints'
