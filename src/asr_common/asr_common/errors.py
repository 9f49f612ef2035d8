"""The errors that commands and nodes report as one clear sentence, one class per subject.

Every command turns an ``AsrError`` into one line on stderr and exit code 2
(``EpisodesFailed``: 1; ``asr_common.cli``); every node into one FATAL line and exit code 2
(``asr_common.node_runtime``).
"""


class AsrError(Exception):
    """Input the stack cannot use; the message is one sentence that says why."""


class ConfigError(AsrError, ValueError):
    """A parameter, argument, launch file or topic list is unusable."""


class BagError(AsrError, RuntimeError):
    """A bag cannot be written, read or repaired."""


class SceneError(AsrError, ValueError):
    """A scene cannot be built or loaded: an unknown built-in scene, an unreadable mesh file, no free space."""


class DataFileError(AsrError, ValueError):
    """A data file (a saved map, network weights) is missing or not in its format."""


class EpisodesFailed(AsrError, RuntimeError):
    """Some episodes of a collection or evaluation failed after their retries; the others were written."""
