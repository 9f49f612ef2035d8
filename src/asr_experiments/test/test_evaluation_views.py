"""asr_evaluate judges each map at its sensor's size: the job's frames decide the test views' side."""

from __future__ import annotations

import pytest

from asr_experiments.evaluation import jobs, view_side
from asr_sim_bridge.sim.builtin_scenes import SeedFamily, seed_for


@pytest.mark.parametrize(('overrides', 'side'), [
    ((), 512),  # the full profile: the sim camera's 512x512
    (('profile:=reduced',), 64),
    (('sim_bridge:width:=96', 'sim_bridge:height:=96'), 96),
    (('sim_bridge:camera_profile:=azure_kinect',), 720),  # 1280x720 frames: square views as tall as them
])
def test_the_test_views_are_as_tall_as_the_jobs_frames(overrides: tuple[str, ...], side: int) -> None:
    job, = jobs(['activegs'], scene='two_room', scene_seeds=[seed_for(SeedFamily.VALIDATION, 0)], run_seeds=[0],
                overrides=overrides)
    assert view_side(job) == side
