"""open_bag names a damaged bag in one BagError, whatever rosbags' parsers raise on it."""

from __future__ import annotations

from pathlib import Path

import pytest

from asr_common.bag.reading import open_bag
from asr_common.errors import BagError


@pytest.mark.parametrize('metadata', [b'\x8e\xff not utf-8', b'rosbag2_bagfile_information: 7\n', b''])
def test_a_damaged_metadata_file_is_one_bag_error_that_names_the_bag(tmp_path: Path, metadata: bytes) -> None:
    bag = tmp_path / 'bag'
    bag.mkdir()
    (bag / 'metadata.yaml').write_bytes(metadata)
    (bag / 'bag.mcap').write_bytes(b'')
    with pytest.raises(BagError, match='is not a readable rosbag2 bag'), open_bag(bag):
        pass
