"""Methods x scenes x seeds in the headless runner, and the paper's Table I from the episodes.

Each job runs one episode without a bag and measures its final map against the
simulated scene on test views kept away from the trajectory. Jobs run in worker
processes, each with its share of the cores.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Iterable, Iterator, NamedTuple

import numpy as np

from asr_policy.episode_bag import NoBag
from asr_policy.headless import load_settings, run_episode
from asr_policy.workers import in_workers

COLUMNS = ('method', 'episodes', 'complete', 'frames', 'path_length', 'psnr', 'ssim', 'lpips', 'depth_mae',
           'coverage', 'completeness', 'decision_time')
HEADINGS = {'method': 'Method', 'episodes': 'Episodes', 'complete': 'Completed', 'frames': 'Frames',
            'path_length': 'Len. (m)', 'psnr': 'PSNR', 'ssim': 'SSIM', 'lpips': 'LPIPS', 'depth_mae': 'DMAE (m)',
            'coverage': 'Cov.', 'completeness': 'Comp.', 'decision_time': 'Tve (s)'}


class Job(NamedTuple):
    method: str
    scene: str
    scene_seed: int
    run_seed: int  # the policy's and the candidate sampling's seed
    overrides: tuple[str, ...]
    views: int
    lpips: tuple[str, str] | None  # trunk and heads weights


class EpisodeRow(NamedTuple):
    method: str
    scene: str
    scene_seed: int
    run_seed: int
    frames: int
    complete: bool
    path_length: float
    psnr: float
    ssim: float
    lpips: float | None
    depth_mae: float
    coverage: float  # of the observable surface, by the frames' own depth points
    completeness: float
    decision_time: float
    wall_seconds: float


def jobs(methods: Iterable[str], *, scene: str, scene_seeds: Iterable[int], run_seeds: Iterable[int],
         overrides: Iterable[str] = (), views: int = 20, lpips: tuple[str, str] | None = None) -> list[Job]:
    return [Job(method=method, scene=scene, scene_seed=scene_seed, run_seed=run_seed, overrides=tuple(overrides),
                views=views, lpips=lpips)
            for scene_seed in scene_seeds for run_seed in run_seeds for method in methods]


def run_job(job: Job) -> EpisodeRow:
    """One episode and its metrics (in a worker process, whose thread count ``run_jobs`` set)."""
    from asr_mapping.coverage import frames_coverage  # noqa: PLC0415
    from asr_mapping.evaluation import evaluate  # noqa: PLC0415
    from asr_mapping.lpips import Lpips  # noqa: PLC0415
    from asr_mapping.metrics import sample_test_views  # noqa: PLC0415
    settings = load_settings([f'sim_bridge:scene:={job.scene}', f'sim_bridge:seed:={job.scene_seed}',
                              f'policy:policy:={job.method}', f'policy:seed:={job.run_seed}',
                              f'skeleton:seed:={job.run_seed}',
                              f'sim_bridge:episode_id:={job.method}_{job.scene_seed}_{job.run_seed}',
                              *job.overrides])
    summary = run_episode(settings, sink=NoBag())
    scene = summary.world
    views = sample_test_views(scene.free_space, job.views, seed=job.scene_seed, trajectory=summary.trajectory)
    network = Lpips.from_files(*job.lpips) if job.lpips else None
    metrics = evaluate(summary.surfels, scene, views, lpips=network)
    t = summary.timings
    decision = float(np.mean(np.add(np.add(t.graph, t.scoring), t.selection))) if t.graph else 0.0
    return EpisodeRow(method=job.method, scene=job.scene, scene_seed=job.scene_seed, run_seed=job.run_seed,
                      frames=summary.frames, complete=summary.terminal, path_length=summary.path_length,
                      psnr=metrics.psnr, ssim=metrics.ssim, lpips=metrics.lpips, depth_mae=metrics.depth_mae,
                      coverage=frames_coverage(scene, summary.poses).final,
                      completeness=metrics.completeness, decision_time=decision, wall_seconds=summary.wall_seconds)


def run_jobs(all_jobs: list[Job], *, processes: int, threads: int) -> Iterator[EpisodeRow]:
    """Rows as the episodes finish (any order), ``processes`` workers of ``threads`` threads each."""
    return in_workers(run_job, all_jobs, processes=processes, threads=threads)


def table(rows: list[EpisodeRow]) -> list[dict]:
    """One row per method: the means over its episodes (LPIPS only where computed)."""
    out = []
    for method in dict.fromkeys(r.method for r in rows):
        mine = [r for r in rows if r.method == method]

        def mean(name: str) -> float | None:
            values = [getattr(r, name) for r in mine if getattr(r, name) is not None]
            return float(np.mean(values)) if values else None
        out.append({'method': method, 'episodes': len(mine), 'complete': sum(r.complete for r in mine),
                    **{name: mean(name) for name in COLUMNS[3:]}})
    return out


def _cell(name: str, value) -> str:
    if value is None:
        return '—'
    if name in ('method', 'episodes', 'complete'):
        return str(value)
    digits = {'psnr': 2, 'frames': 1, 'path_length': 2}.get(name, 3)
    return f'{value:.{digits}f}'


def write_tables(rows: list[EpisodeRow], folder: Path) -> tuple[Path, Path, Path]:
    """episodes.csv (one row per episode), table.csv and table.md (one row per method)."""
    folder.mkdir(parents=True, exist_ok=True)
    episodes, summary_csv, markdown = folder / 'episodes.csv', folder / 'table.csv', folder / 'table.md'
    with episodes.open('w', newline='') as handle:
        writer = csv.writer(handle)
        writer.writerow(EpisodeRow._fields)
        writer.writerows(sorted(rows, key=lambda r: (r.method, r.scene_seed, r.run_seed)))
    summary = table(rows)
    with summary_csv.open('w', newline='') as handle:
        writer = csv.DictWriter(handle, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(summary)
    lines = ['| ' + ' | '.join(HEADINGS[c] for c in COLUMNS) + ' |', '|' + '---|' * len(COLUMNS)]
    lines += ['| ' + ' | '.join(_cell(c, row[c]) for c in COLUMNS) + ' |' for row in summary]
    markdown.write_text('\n'.join(lines) + '\n')
    return episodes, summary_csv, markdown
