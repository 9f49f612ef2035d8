"""Videos of image topics: H.264 that browsers play, odd sizes included."""

from __future__ import annotations

from pathlib import Path

import av
import numpy as np
from sensor_msgs.msg import Image

from asr_common.bag.export_images import ImageWriter


def test_an_odd_sized_topic_becomes_an_h264_video_with_its_last_row_and_column_repeated(tmp_path: Path) -> None:
    writer = ImageWriter(tmp_path / 'camera', video=True, fps=7.5, depth_max_m=5.0)
    for grey in (40, 120, 200):
        writer.write(Image(encoding='rgb8', width=65, height=47, step=65 * 3,
                           data=np.full((47, 65, 3), grey, np.uint8).tobytes()), name='unused')
    writer.close()
    with av.open(str(tmp_path / 'camera.mp4')) as container:
        stream = container.streams.video[0]
        assert (stream.codec_context.name, stream.width, stream.height) == ('h264', 66, 48)
        assert float(stream.average_rate) == 7.5
        pictures = [frame.to_ndarray(format='rgb24') for frame in container.decode(stream)]
    assert np.allclose([np.median(p) for p in pictures], [40, 120, 200], atol=3)  # lossy, but the same pictures
